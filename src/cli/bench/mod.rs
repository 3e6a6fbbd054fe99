//! `plahx bench …`: benchmark data (generate, import) and measurements (compare, planners,
//! sweep, cluster).

mod baselines;
mod cluster;
mod compare;
mod generate;
mod ground;
mod import;
mod planners;
mod scale;
mod sweep;
mod translate;

use super::Exit;
use clap::{Args, Subcommand};

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(subcommand)]
    command: BenchCommand,
}

#[derive(Subcommand, Debug)]
enum BenchCommand {
    /// Generate a benchmark of one of the paper's four domains (tasks in natural language,
    /// ground-truth abstractions, PDDL problems, index.jsonl).
    Generate(generate::GenerateArgs),
    /// Import SayCanPay episodes (goal, initial state, oracle steps) as PDDL problems and plans.
    ImportSaycanpay(import::ImportArgs),
    /// Our A* + hFF against Fast Downward's astar(ff()) side by side (Fast Downward found as for `sweep`).
    Compare(compare::CompareArgs),
    /// PLAHX beside our A*, our GBFS and Fast Downward's lama-first and astar(ff()) on IPC
    /// instances and the paper's four domains (Fast Downward found as for `sweep`).
    Planners(planners::PlannersArgs),
    /// Ground actions with and without mutex pruning, its CPU-time ratio, and Fast Downward's
    /// translator operator counts beside them (needs ../shared).
    Ground(ground::GroundBenchArgs),
    /// PLAHX's default on IPC instances larger than the paper's beside lama-first,
    /// astar(ff()) and our GBFS (coverage, population share, lengths, CPU ratio), or with
    /// --pop the N_pop scaling experiment (Fast Downward found as for `sweep`).
    Scale(scale::ScaleArgs),
    /// Sensitivity of the population search to N_pop × l_max (the paper's Figures 3–4).
    Sweep(sweep::SweepArgs),
    /// The translation stage: PLAHX and the LLM baselines (LLM-P-FD, LLM-P-FF, ISR-LLM) on
    /// generated benchmarks with any backend (the paper's Tables 1–2 and Fig. 2).
    Translate(Box<translate::TranslateBenchArgs>),
    /// Cluster transports: signal round trip over shm, gRPC and raw TCP between two processes,
    /// and zenoh's detection of a killed or stopped worker.
    Cluster(cluster::ClusterArgs),
}

pub fn run(a: BenchArgs) -> Exit {
    match a.command {
        BenchCommand::Generate(a) => generate::run(a),
        BenchCommand::ImportSaycanpay(a) => import::run(a),
        BenchCommand::Compare(a) => compare::run(a),
        BenchCommand::Sweep(a) => sweep::run(a),
        BenchCommand::Ground(a) => ground::run(a),
        BenchCommand::Planners(a) => planners::run(a),
        BenchCommand::Translate(a) => translate::run(*a),
        BenchCommand::Scale(a) => scale::run(a),
        BenchCommand::Cluster(a) => cluster::run(a),
    }
}

/// The distinct group names of `rows` in order of first appearance (rows of one group need
/// not be adjacent: the sweep engine finishes jobs largest first).
fn groups_in_order<'a>(groups: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for g in groups {
        if !out.iter().any(|o| o == g) {
            out.push(g.to_string());
        }
    }
    out
}

/// `r`, or the bad-input exit after printing its error: what a bench does with a flag or a
/// file it cannot use.
fn input<T>(r: Result<T, String>) -> Result<T, Exit> {
    r.map_err(|e| {
        eprintln!("error: {e}");
        Exit::InputError
    })
}

/// `../shared` (or `--shared`) for a bench that reports timings, warning first when this
/// build's timings would mislead.
fn timing_shared_dir(arg: &Option<std::path::PathBuf>) -> Result<std::path::PathBuf, Exit> {
    let shared = input(baselines::shared_dir(arg))?;
    if cfg!(debug_assertions) {
        eprintln!("warning: this is a debug build; build with --release for meaningful timings");
    }
    Ok(shared)
}

/// The exit of a bench body whose early returns are `Err(exit)`.
fn exit_of(body: Result<Exit, Exit>) -> Exit {
    match body {
        Ok(exit) | Err(exit) => exit,
    }
}
