//! `plahx`: the one command-line entry of the PLAHX planner.

mod cli;
mod examples;

use clap::Parser;
use std::process::ExitCode;

/// The exit status of a process that SIGPIPE ended (128 + 13), as shells report it.
const EXIT_BROKEN_PIPE: i32 = 141;

/// `plahx … | head` closes standard output early: end quietly with SIGPIPE's status, as Unix
/// tools do, instead of the panic `println!` raises on a broken pipe (Rust ignores SIGPIPE, and
/// restoring it would also kill a client whose gRPC socket closes).
fn end_quietly_when_stdout_closes() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.starts_with("failed printing to stdout") && message.contains("Broken pipe") {
            std::process::exit(EXIT_BROKEN_PIPE);
        }
        default(info);
    }));
}

fn main() -> ExitCode {
    end_quietly_when_stdout_closes();
    let args = cli::Cli::parse();
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(args.log_level()));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .init();
    let code = cli::run(args);
    ExitCode::from(code as u8)
}
