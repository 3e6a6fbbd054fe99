//! `plahx bench generate`: write a benchmark of one of the paper's four domains.

use crate::cli::Exit;
use clap::Args;
use plahx_domains::generate::{generate, stats, write_benchmark, GenerateOptions};
use plahx_domains::Domain;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(
    after_help = "Writes DIR/domain.pddl, DIR/index.jsonl, DIR/stats.json and per instance \
DIR/<id>/{task.txt, abstraction.txt, problem.pddl, optimal.plan}; prints the statistics beside the \
paper's. The same --seed gives the same files."
)]
pub struct GenerateArgs {
    /// blocks, hanoi, grippers or rearrangement.
    #[arg(long)]
    domain: Domain,
    /// Number of instances [default: the paper's: 299 / 757 / 896 / 497].
    #[arg(long, value_name = "N")]
    count: Option<usize>,
    /// Random seed.
    #[arg(long, value_name = "S", default_value_t = 0)]
    seed: u64,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

pub fn run(a: GenerateArgs) -> Exit {
    let opts = GenerateOptions {
        domain: a.domain,
        count: a.count.unwrap_or(a.domain.paper().count),
        seed: a.seed,
    };
    let progress = |p: plahx_domains::generate::Progress| {
        eprintln!(
            "generating {}: {}/{} instances ({} candidates)",
            opts.domain, p.accepted, p.wanted, p.candidates
        );
    };
    let instances = match generate(&opts, &progress) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::Failure;
        }
    };
    if let Err(e) = write_benchmark(&a.out, opts.domain, &instances) {
        eprintln!("error: cannot write {}: {e}", a.out.display());
        return Exit::Failure;
    }
    println!("{}", stats(opts.domain, &instances));
    Exit::Success
}
