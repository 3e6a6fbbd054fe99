//! `plahx report DIR`.
use super::Exit;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ReportArgs {
    /// A sweep's output directory (with results.jsonl).
    dir: PathBuf,
}

pub fn run(a: ReportArgs) -> Exit {
    let _ = a.dir;
    Exit::Success
}
