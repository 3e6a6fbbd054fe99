//! Subcommands and the process exit codes they share.

mod bench;
mod client;
mod cluster;
mod daemon;
mod ground;
mod llm;
mod model;
mod peer;
mod plan;
mod report;
mod solve;
mod sweep;
mod translate;
mod validate;
mod watch;

use clap::{Parser, Subcommand};
use plahx_core::pddl::{Diagnostic, LiftedTask, SourceFile};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Exit codes of every subcommand, modelled on Fast Downward's driver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Exit {
    /// A plan was found and validated (`plan`), or the plan is valid (`validate`).
    Success = 0,
    /// `validate`: the plan is invalid. Any command: an internal error.
    Failure = 1,
    /// Bad input: unreadable or malformed PDDL or plan, bad flags.
    InputError = 2,
    /// `solve`/`translate`: the model's translation failed (syntax or semantic error, context
    /// overflow); the class is printed.
    TranslationFailed = 3,
    /// The task is proved unsolvable.
    Unsolvable = 10,
    /// An incomplete configuration stopped without a plan and without a proof.
    NoPlanIncomplete = 12,
    /// The expansion limit was reached.
    NodeLimit = 21,
    /// The memory limit was reached.
    MemoryLimit = 22,
    /// The time limit was reached.
    TimeLimit = 23,
    /// Interrupted (Ctrl-C).
    Interrupted = 130,
}

pub const EXIT_CODES_HELP: &str = "\
Exit codes:
    0    solved: a plan was found and passed the validator (validate: plan valid)
    1    validate: plan invalid; otherwise an internal error
    2    input error: unreadable or malformed PDDL or plan file, bad arguments
    3    solve/translate: the translation failed (syntax error, context overflow, …)
   10    proved unsolvable
   12    no plan found by an incomplete configuration (nothing proved)
   21    expansion limit reached
   22    memory limit reached
   23    time limit reached
  130    interrupted (Ctrl-C)
  141    standard output closed before everything was written (`| head`)";

#[derive(Parser, Debug)]
#[command(
    name = "plahx",
    version,
    about = "PLAHX: validated plans from PDDL tasks and from tasks in plain language",
    after_help = EXIT_CODES_HELP
)]
pub struct Cli {
    /// More log output on stderr (-v info, -vv debug); RUST_LOG overrides.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    /// Only errors on stderr.
    #[arg(short, long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

impl Cli {
    pub fn log_level(&self) -> &'static str {
        match (self.quiet, self.verbose) {
            (true, _) => "error",
            (_, 0) => "warn",
            (_, 1) => "info",
            _ => "debug",
        }
    }
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Find a plan for a PDDL domain and problem, validate it, and print it.
    Plan(Box<plan::PlanArgs>),
    /// Check a plan against a domain and problem (independent of the planner's grounding).
    Validate(validate::ValidateArgs),
    /// Ground a task and report its size (|A| ground actions, |F| facts).
    Ground(ground::GroundArgs),
    /// Plan a task given in words: translate it to Z with a language model, then plan,
    /// validate and print the plan.
    Solve(Box<solve::SolveArgs>),
    /// Translate a task given in words to its abstraction Z and check it (no planning).
    Translate(Box<translate::TranslateArgs>),
    /// The language models: fetch the default GGUF, show where it is, list cached models.
    Model(model::ModelArgs),
    /// Benchmarks: generate and import task sets, compare against reference planners.
    Bench(bench::BenchArgs),
    /// Single-machine cluster: start a coordinator and N workers, run a command against them.
    Cluster(cluster::ClusterArgs),
    /// Run the cluster coordinator (jobs, grounding, f_global, archive, islands on workers).
    Coordinator(daemon::CoordinatorArgs),
    /// Run a cluster worker (the generations of the islands the coordinator places here).
    Worker(daemon::WorkerArgs),
    /// Run an experiment: a TOML spec's jobs (instances × planners × grid × seeds) on the
    /// cluster, resumable, one JSON line per finished job in DIR/results.jsonl.
    Sweep(Box<sweep::SweepArgs>),
    /// Summarise a sweep directory: report.md, CSV tables, SVG and PNG figures.
    Report(report::ReportArgs),
    /// Print a coordinator's events live.
    Watch(watch::WatchArgs),
    /// Show a coordinator's workers and jobs.
    Status(watch::StatusArgs),
    /// The far end of a transport for `bench cluster` and the tests (not for direct use).
    #[command(hide = true)]
    TransportPeer(peer::PeerArgs),
}

pub fn run(cli: Cli) -> Exit {
    match cli.command {
        Command::Plan(a) => plan::run(*a),
        Command::Validate(a) => validate::run(a),
        Command::Ground(a) => ground::run(a),
        Command::Solve(a) => solve::run(*a),
        Command::Translate(a) => translate::run(*a),
        Command::Model(a) => model::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Cluster(a) => cluster::run(a),
        Command::Coordinator(a) => daemon::coordinator(a),
        Command::Worker(a) => daemon::worker(a),
        Command::Sweep(a) => sweep::run(*a),
        Command::Report(a) => report::run(a),
        Command::Watch(a) => watch::run(a),
        Command::Status(a) => watch::status(a),
        Command::TransportPeer(a) => peer::run(a),
    }
}

/// Prints a diagnostic to stderr (errors and warnings share the format).
pub fn report(d: &Diagnostic) {
    eprintln!("{d}");
}

/// Reads and checks a task, printing warnings; an error is printed and returned as `Err`.
pub fn load_task(domain: &Path, problem: &Path) -> Result<LiftedTask, Exit> {
    let d = SourceFile::read(domain).map_err(input_error)?;
    let p = SourceFile::read(problem).map_err(input_error)?;
    load_task_sources(&d, &p)
}

pub fn load_task_sources(d: &SourceFile, p: &SourceFile) -> Result<LiftedTask, Exit> {
    let (task, warnings) = plahx_core::pddl::parse_task(d, p).map_err(input_error)?;
    for w in &warnings {
        tracing::warn!("{w}");
    }
    Ok(task)
}

fn input_error(d: Diagnostic) -> Exit {
    report(&d);
    Exit::InputError
}

/// A flag set by Ctrl-C; the first press asks searches to stop, the second exits at once.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let _ = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(Exit::Interrupted as i32);
        }
        eprintln!("interrupted: stopping (press Ctrl-C again to exit at once)");
    });
    flag
}
