//! Helpers shared by the integration tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `plahx` binary built for these tests.
pub fn plahx() -> Command {
    Command::new(env!("CARGO_BIN_EXE_plahx"))
}

/// Runs `plahx` with `args`, returning its output.
pub fn run(args: &[&str]) -> Output {
    plahx().args(args).output().expect("plahx runs")
}

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `../shared` beside the checkout (or `$PLAHX_SHARED`), if present. Tests that need the
/// reference material call [`skip`] when it is absent.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("PLAHX_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join("..").join("shared"));
    dir.join("README.md").is_file().then_some(dir)
}

/// Prints why a test does nothing (visible with `--nocapture` and in nextest output).
pub fn skip(reason: &str) {
    eprintln!("SKIPPED: {reason}");
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write test file");
    p
}
