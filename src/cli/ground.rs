//! `plahx ground`.

use super::{load_task, Exit};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct GroundArgs {
    /// PDDL domain file.
    #[arg(long, short = 'd')]
    domain: PathBuf,
    /// PDDL problem file.
    #[arg(long, short = 'p')]
    problem: PathBuf,
    /// Print the whole ground task (facts, actions, initial state, goal) as JSON.
    #[arg(long)]
    dump: bool,
    /// Print the size report as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: GroundArgs) -> Exit {
    let task = match load_task(&a.domain, &a.problem) {
        Ok(t) => t,
        Err(e) => return e,
    };
    let g = plahx_core::ground::ground(&task);
    if a.dump {
        println!(
            "{}",
            serde_json::to_string(&g).expect("ground tasks serialise")
        );
    } else if a.json {
        let mut v = serde_json::to_value(&g.stats).expect("stats serialise");
        v["unsolvable"] = serde_json::json!(g.unsolvable);
        println!("{v}");
    } else {
        println!(
            "{}/{}: |A| = {} ground actions, |F| = {} facts ({} static atoms; {} duplicate and {} no-op actions removed) in {:.3}s",
            g.domain,
            g.problem,
            g.stats.actions,
            g.stats.facts,
            g.stats.static_atoms,
            g.stats.duplicate_actions_removed,
            g.stats.noop_actions_removed,
            g.stats.seconds
        );
        if let Some(why) = &g.unsolvable {
            println!("unsolvable: {why}");
        }
    }
    Exit::Success
}
