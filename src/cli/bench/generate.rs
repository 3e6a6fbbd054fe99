//! Placeholder: being written (see the issue tracker).

use crate::cli::Exit;
use clap::Args;

#[derive(Args, Debug)]
pub struct GenerateArgs {}

pub fn run(_: GenerateArgs) -> Exit {
    eprintln!("error: not available yet");
    Exit::Failure
}
