//! Placeholder: being written (see the issue tracker).

use crate::cli::Exit;
use clap::Args;

#[derive(Args, Debug)]
pub struct CompareArgs {}

pub fn run(_: CompareArgs) -> Exit {
    eprintln!("error: not available yet");
    Exit::Failure
}
