//! Placeholder: being written (see the issue tracker).

use crate::cli::Exit;
use clap::Args;

#[derive(Args, Debug)]
pub struct ImportArgs {}

pub fn run(_: ImportArgs) -> Exit {
    eprintln!("error: not available yet");
    Exit::Failure
}
