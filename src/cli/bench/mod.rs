//! `plahx bench …`: benchmark data (generate, import) and measurements (compare).

mod compare;
mod generate;
mod import;
mod svg;
mod sweep;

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
    /// Our A* + hFF against Fast Downward's astar(ff()) side by side (needs ../shared/tools).
    Compare(compare::CompareArgs),
    /// Sensitivity of the population search to N_pop × l_max (the paper's Figures 3–4).
    Sweep(sweep::SweepArgs),
}

pub fn run(a: BenchArgs) -> Exit {
    match a.command {
        BenchCommand::Generate(a) => generate::run(a),
        BenchCommand::ImportSaycanpay(a) => import::run(a),
        BenchCommand::Compare(a) => compare::run(a),
        BenchCommand::Sweep(a) => sweep::run(a),
    }
}
