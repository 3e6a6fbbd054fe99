//! `plahx plan`.

use super::{interrupt_flag, load_task, load_task_sources, Exit, EXIT_CODES_HELP};
use crate::examples;
use clap::Args;
use plahx_core::ground::ground;
use plahx_core::heuristic::HeuristicKind;
use plahx_core::pddl::SourceFile;
use plahx_core::plan::format_plan;
use plahx_core::planner::{search_and_validate, Algorithm, PlanReport, Status};
use plahx_core::search::{LimitKind, Limits, SearchOptions};
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
#[command(after_help = EXIT_CODES_HELP)]
pub struct PlanArgs {
    /// PDDL domain file.
    #[arg(
        long,
        short = 'd',
        required_unless_present = "example",
        requires = "problem"
    )]
    domain: Option<PathBuf>,
    /// PDDL problem file.
    #[arg(
        long,
        short = 'p',
        required_unless_present = "example",
        requires = "domain"
    )]
    problem: Option<PathBuf>,
    /// Plan a bundled task instead of files (`--example list` shows them).
    #[arg(long, conflicts_with_all = ["domain", "problem"])]
    example: Option<String>,
    /// Search algorithm.
    #[arg(long, default_value = "astar", value_parser = ["astar", "gbfs"])]
    planner: String,
    /// Heuristic: ff (hFF), add (hadd), max (hmax, admissible: optimal plans with astar),
    /// goalcount, blind.
    #[arg(long, default_value = "ff")]
    heuristic: HeuristicKind,
    /// Search time limit in seconds.
    #[arg(long, value_name = "S")]
    time_limit: Option<f64>,
    /// Maximum number of expansions.
    #[arg(long, value_name = "N")]
    node_limit: Option<u64>,
    /// Approximate search memory limit in MiB.
    #[arg(long, value_name = "MIB")]
    memory_limit: Option<usize>,
    /// Write the plan to FILE (IPC format) instead of standard output.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Print one JSON object with the plan and statistics on standard output.
    #[arg(long)]
    json: bool,
}

pub fn run(a: PlanArgs) -> Exit {
    let started = Instant::now();
    let lifted = match &a.example {
        Some(name) => match examples::find(name) {
            Some(e) => load_task_sources(
                &SourceFile::new(format!("<example {}>/domain.pddl", e.name), e.domain),
                &SourceFile::new(format!("<example {}>/problem.pddl", e.name), e.problem),
            ),
            None => {
                if name != "list" {
                    eprintln!("error: unknown example `{name}`");
                }
                eprintln!("bundled examples:");
                for e in examples::EXAMPLES {
                    eprintln!("  {:<14} {}", e.name, e.about);
                }
                return if name == "list" {
                    Exit::Success
                } else {
                    Exit::InputError
                };
            }
        },
        None => load_task(a.domain.as_ref().unwrap(), a.problem.as_ref().unwrap()),
    };
    let lifted = match lifted {
        Ok(t) => t,
        Err(e) => return e,
    };
    let algorithm: Algorithm = a.planner.parse().expect("clap restricts the values");
    let options = SearchOptions {
        limits: Limits {
            time: a.time_limit.map(Duration::from_secs_f64),
            expansions: a.node_limit,
            memory_bytes: a.memory_limit.map(|m| m << 20),
        },
        bound: None,
        cancel: Some(interrupt_flag()),
        preferred_operators: algorithm == Algorithm::Gbfs,
    };
    let task = ground(&lifted);
    tracing::info!(
        actions = task.stats.actions,
        facts = task.stats.facts,
        seconds = task.stats.seconds,
        "grounded"
    );
    let report = search_and_validate(&lifted, &task, algorithm, a.heuristic, &options, started);
    emit(&a, &report)
}

fn emit(a: &PlanArgs, r: &PlanReport) -> Exit {
    let exit = match r.status {
        Status::Solved => Exit::Success,
        Status::Unsolvable => Exit::Unsolvable,
        Status::NoPlan => Exit::NoPlanIncomplete,
        Status::Limit => match r.limit {
            Some(LimitKind::Nodes) => Exit::NodeLimit,
            Some(LimitKind::Memory) => Exit::MemoryLimit,
            _ => Exit::TimeLimit,
        },
        Status::Cancelled => Exit::Interrupted,
        Status::InternalError => Exit::Failure,
    };
    if r.status == Status::Solved {
        let text = format_plan(&r.plan);
        if let Some(path) = &a.out {
            if let Err(e) = std::fs::write(path, &text) {
                eprintln!("error: cannot write {}: {e}", path.display());
                return Exit::Failure;
            }
        } else if !a.json {
            print!("{text}");
        }
    }
    if a.json {
        println!("{}", serde_json::to_string(r).expect("reports serialise"));
    } else {
        let what = match r.status {
            Status::Solved => format!("solved: plan of length {} (validated)", r.length),
            Status::Unsolvable => format!(
                "unsolvable: {}",
                r.reason.as_deref().unwrap_or("proved by exhaustive search")
            ),
            Status::NoPlan => "no plan found (incomplete configuration)".into(),
            Status::Limit => format!(
                "stopped: {:?} limit reached",
                r.limit.unwrap_or(LimitKind::Time)
            ),
            Status::Cancelled => "interrupted".into(),
            Status::InternalError => {
                format!("internal error: {}", r.reason.as_deref().unwrap_or(""))
            }
        };
        eprintln!("{what}");
        eprintln!(
            "|A| = {}, |F| = {}; expanded {}, generated {}, evaluated {}; grounding {:.3}s, search {:.3}s, total {:.3}s",
            r.ground_actions,
            r.ground_facts,
            r.expanded,
            r.generated,
            r.evaluated,
            r.grounding_seconds,
            r.search_seconds,
            r.total_seconds
        );
    }
    exit
}
