//! Search behaviour the population search relies on: the shared bound, restricted views,
//! limits and cancellation.

use super::*;
use crate::ground::{ground, GroundTask};
use crate::heuristic::HeuristicKind;
use crate::pddl::{parse_task, SourceFile};
use std::sync::atomic::AtomicBool;

/// A ring of `n` cells: from c0 the goal c{n/2} is n/2 steps away either way.
fn ring(n: usize) -> GroundTask {
    let d = "(define (domain ring) (:predicates (at ?x) (next ?x ?y))
      (:action step :parameters (?x ?y) :precondition (and (at ?x) (next ?x ?y)) :effect (and (at ?y) (not (at ?x)))))";
    let cells: Vec<String> = (0..n).map(|i| format!("c{i}")).collect();
    let links: Vec<String> = (0..n)
        .map(|i| format!("(next c{i} c{})", (i + 1) % n))
        .collect();
    let back: Vec<String> = (0..n)
        .map(|i| format!("(next c{} c{i})", (i + 1) % n))
        .collect();
    let p = format!(
        "(define (problem p) (:domain ring) (:objects {}) (:init (at c0) {} {}) (:goal (at c{})))",
        cells.join(" "),
        links.join(" "),
        back.join(" "),
        n / 2
    );
    ground(
        &parse_task(&SourceFile::new("d", d), &SourceFile::new("p", p))
            .unwrap()
            .0,
    )
}

fn run(task: &SearchTask, options: &SearchOptions) -> SearchResult {
    let mut h = HeuristicKind::Ff.build(task);
    astar(task, h.as_mut(), options)
}

#[test]
fn the_bound_prunes_and_is_lowered_by_a_plan() {
    let g = ring(10);
    let view = SearchTask::new(&g);
    let tight = SharedBound::new(5); // optimal cost is 5: f ≥ 5 is pruned, no plan
    let r = run(
        &view,
        &SearchOptions {
            bound: Some(tight.clone()),
            ..Default::default()
        },
    );
    assert_eq!(r.outcome, Outcome::BoundExhausted);
    assert!(r.stats.pruned_by_bound > 0);
    assert_eq!(tight.get(), 5, "no plan, no change");
    let loose = SharedBound::new(6);
    let r = run(
        &view,
        &SearchOptions {
            bound: Some(loose.clone()),
            ..Default::default()
        },
    );
    assert!(
        matches!(r.outcome, Outcome::Solved { cost: 5, .. }),
        "{:?}",
        r.outcome
    );
    assert_eq!(loose.get(), 5, "the plan lowered the bound");
}

#[test]
fn bounded_gbfs_returns_only_plans_cheaper_than_the_bound() {
    let g = ring(10);
    let view = SearchTask::new(&g);
    let greedy = |bound: Option<SharedBound>| {
        let mut h = HeuristicKind::Ff.build(&view);
        let options = SearchOptions {
            bound,
            preferred_operators: true,
            ..Default::default()
        };
        gbfs(&view, h.as_mut(), &options)
    };
    assert!(matches!(
        greedy(None).outcome,
        Outcome::Solved { cost: 5, .. }
    ));
    let tight = SharedBound::new(5);
    let r = greedy(Some(tight.clone()));
    assert_eq!(
        r.outcome,
        Outcome::BoundExhausted,
        "not Exhausted: the task has plans"
    );
    assert!(r.stats.pruned_by_bound > 0);
    assert_eq!(tight.get(), 5);
    let loose = SharedBound::new(6);
    let r = greedy(Some(loose.clone()));
    assert!(
        matches!(r.outcome, Outcome::Solved { cost: 5, .. }),
        "{:?}",
        r.outcome
    );
    assert_eq!(loose.get(), 5, "the plan lowered the bound");
}

#[test]
fn a_restricted_view_searches_only_its_actions() {
    let g = ring(10);
    // Only the clockwise steps: still a plan of 5.
    let clockwise: Vec<u32> = (0..g.actions.len() as u32)
        .filter(|&a| {
            let n = &g.actions[a as usize].name;
            let parts: Vec<usize> = n
                .trim_matches(|c| c == '(' || c == ')')
                .split(' ')
                .skip(1)
                .map(|c| c[1..].parse().unwrap())
                .collect();
            parts[1] == (parts[0] + 1) % 10
        })
        .collect();
    assert_eq!(clockwise.len(), 10);
    let view = SearchTask::restricted(&g, &clockwise);
    assert!(!view.is_complete());
    let r = run(
        &view,
        &SearchOptions {
            record_expanded_ops: true,
            ..Default::default()
        },
    );
    let plan = r.plan().expect("clockwise reaches the goal");
    assert!(
        plan.iter().all(|a| clockwise.contains(a)),
        "plans use global indices of the subset"
    );
    assert!(r.expanded_ops.iter().all(|a| clockwise.contains(a)));
    assert!(!r.expanded_ops.is_empty());
    // Without the step into the goal cell there is nothing to find.
    let without: Vec<u32> = clockwise
        .iter()
        .copied()
        .filter(|&a| !g.actions[a as usize].name.ends_with(" c5)"))
        .collect();
    let view = SearchTask::restricted(&g, &without);
    let r = run(&view, &SearchOptions::default());
    assert_eq!(r.outcome, Outcome::Exhausted);
    assert_eq!(
        r.stats.expanded, 0,
        "hFF over the subset sees the dead end at once"
    );
}

#[test]
fn limits_and_cancellation_stop_the_search() {
    let g = ring(60);
    let view = SearchTask::new(&g);
    let mut h = HeuristicKind::Blind.build(&view);
    let r = astar(
        &view,
        h.as_mut(),
        &SearchOptions {
            limits: Limits {
                expansions: Some(7),
                ..Default::default()
            },
            ..Default::default()
        },
    );
    assert_eq!(r.outcome, Outcome::Limit(LimitKind::Nodes));
    assert_eq!(r.stats.expanded, 7);
    let cancel = Arc::new(AtomicBool::new(true));
    let r = astar(
        &view,
        h.as_mut(),
        &SearchOptions {
            cancel: Some(cancel),
            ..Default::default()
        },
    );
    assert_eq!(r.outcome, Outcome::Cancelled);
    let r = astar(
        &view,
        h.as_mut(),
        &SearchOptions {
            limits: Limits {
                memory_bytes: Some(1),
                ..Default::default()
            },
            ..Default::default()
        },
    );
    assert_eq!(r.outcome, Outcome::Limit(LimitKind::Memory));
}

#[test]
fn astar_and_gbfs_agree_with_the_simulator() {
    for n in [4, 9, 16] {
        let g = ring(n);
        let view = SearchTask::new(&g);
        for preferred in [false, true] {
            let mut h = HeuristicKind::Ff.build(&view);
            let r = gbfs(
                &view,
                h.as_mut(),
                &SearchOptions {
                    preferred_operators: preferred,
                    ..Default::default()
                },
            );
            let end = g.simulate(r.plan().unwrap()).unwrap();
            assert!(g.is_goal(&end));
        }
        let r = run(&view, &SearchOptions::default());
        let plan = r.plan().unwrap();
        assert_eq!(plan.len(), n / 2, "A* + hFF is exact on a ring");
        assert!(g.is_goal(&g.simulate(plan).unwrap()));
    }
}

#[test]
fn the_registry_interns_states() {
    let mut r = registry::StateRegistry::new(2);
    let states: Vec<[u64; 2]> = (0..1000u64).map(|i| [i * 7919, i ^ 0xdead_beef]).collect();
    for (i, s) in states.iter().enumerate() {
        assert_eq!(r.insert(s), (i as u32, true));
    }
    for (i, s) in states.iter().enumerate() {
        assert_eq!(r.insert(s), (i as u32, false));
        assert_eq!(r.get(i as u32), s);
        assert_eq!(r.find(s), Some(i as u32));
    }
    assert_eq!(r.find(&[1, 1]), None);
    assert_eq!(r.len(), 1000);
}
