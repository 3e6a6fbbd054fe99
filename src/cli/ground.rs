//! `plahx ground`.

use super::{load_task, Exit};
use clap::Args;
use plahx_core::ground::{ground_with, GroundOptions, GroundTask, GroupKind, H2Mode};
use plahx_core::pddl::LiftedTask;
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
    /// List the invariants found and the mutex groups (exactly-one or at-most-one) they give.
    #[arg(long, conflicts_with_all = ["dump", "json"])]
    mutexes: bool,
    /// Keep actions whose preconditions are mutex (no invariant synthesis, no h²), to measure
    /// what the pruning removes.
    #[arg(long)]
    no_mutex_pruning: bool,
    /// The h² pass after the invariants: auto (on tasks up to a size limit), always, never.
    #[arg(long, value_name = "WHEN", default_value = "auto", value_parser = ["auto", "always", "never"])]
    h2: String,
}

pub fn run(a: GroundArgs) -> Exit {
    let task = match load_task(&a.domain, &a.problem) {
        Ok(t) => t,
        Err(e) => return e,
    };
    let options = GroundOptions {
        mutex_pruning: !a.no_mutex_pruning,
        h2: match a.h2.as_str() {
            "always" => H2Mode::Always,
            "never" => H2Mode::Never,
            _ => H2Mode::Auto,
        },
        ..GroundOptions::default()
    };
    let g = ground_with(&task, &options);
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
        if a.no_mutex_pruning {
            println!("  mutex pruning: off");
        } else {
            println!(
                "  mutexes: {} invariants, {} mutex groups; removed {} actions with mutex preconditions, then {} actions and {} facts no longer reachable",
                st.invariants,
                st.mutex_groups,
                st.mutex_actions_removed,
                st.mutex_unreachable_actions,
                st.mutex_unreachable_facts
            );
            if st.h2 {
                println!(
                    "  h²: removed {} actions with mutex preconditions and {} unreachable facts",
                    st.h2_actions_removed, st.h2_unreachable_facts
                );
            } else {
                println!(
                    "  h²: not run (--h2 never, or the task is over the size limit of --h2 auto)"
                );
            }
        }
        if let Some(why) = &g.unsolvable {
            println!("unsolvable: {why}");
        }
        if a.mutexes {
            print_mutexes(&task, &g);
        }
    }
    Exit::Success
}

fn print_mutexes(task: &LiftedTask, g: &GroundTask) {
    println!("invariants (?j: parameter, *: counted; at most one atom per parameter binding):");
    for (i, inv) in g.invariants.iter().enumerate() {
        let kind = if inv.count_preserving {
            "count-preserving"
        } else {
            "may lose its atom"
        };
        println!("  [{i}] {}  ({kind})", inv.describe(&task.domain));
    }
    println!("mutex groups:");
    for (grp, (kind, names)) in g.mutex_groups.groups.iter().zip(g.mutex_groups.named(g)) {
        let kind = match kind {
            GroupKind::ExactlyOne => "exactly one",
            GroupKind::AtMostOne => "at most one",
        };
        println!("  [{}] {kind}: {}", grp.invariant, names.join(" "));
    }
}
