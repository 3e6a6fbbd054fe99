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
        let st = &g.stats;
        println!(
            "{}/{}: |A| = {} ground actions, |F| = {} facts in {:.3}s",
            g.domain, g.problem, st.actions, st.facts, st.seconds
        );
        println!(
            "  relaxed-reachable: {} actions, {} fluent facts, {} static atoms; removed: {} irrelevant actions, {} irrelevant facts, {} duplicate and {} no-op actions",
            st.reachable_actions,
            st.reachable_facts,
            st.static_atoms,
            st.irrelevant_actions_removed,
            st.irrelevant_facts_removed,
            st.duplicate_actions_removed,
            st.noop_actions_removed
        );
        if let Some(why) = &g.unsolvable {
            println!("unsolvable: {why}");
        }
    }
    Exit::Success
}
