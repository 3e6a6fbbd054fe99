//! Heuristic values on tasks small enough to check by hand, and the relations between
//! heuristics that must hold on every state.

use super::*;
use crate::ground::ground;
use crate::pddl::{parse_task, SourceFile};
use crate::planner::{solve, Algorithm};
use crate::search::{registry::pack, SearchOptions, SearchTask};
use crate::test_fixtures::{logistics_problem as problem, LOGISTICS};

fn evaluate_all(goal: &str) -> Vec<(HeuristicKind, Option<u32>)> {
    let (lifted, _) = parse_task(
        &SourceFile::new("d", LOGISTICS),
        &SourceFile::new("p", problem(goal)),
    )
    .unwrap();
    let g = ground(&lifted);
    let view = SearchTask::new(&g);
    let init = view.initial_state();
    HeuristicKind::ALL
        .iter()
        .map(|&k| (k, k.build(&view).evaluate(&init)))
        .collect()
}

fn value(v: &[(HeuristicKind, Option<u32>)], k: HeuristicKind) -> Option<u32> {
    v.iter().find(|(kind, _)| *kind == k).unwrap().1
}

#[test]
fn values_by_hand() {
    // Deliver x from a to d: load, drive a→b→c→d, unload = 5 steps, every one a landmark.
    // hmax takes the costlier precondition of the unload, (at v d) after 3 drives: 1 + 3.
    let v = evaluate_all("(lies x d)");
    assert_eq!(value(&v, HeuristicKind::Ff), Some(5));
    assert_eq!(value(&v, HeuristicKind::Max), Some(4));
    assert_eq!(value(&v, HeuristicKind::Lmcut), Some(5));
    assert_eq!(value(&v, HeuristicKind::GoalCount), Some(1));
    assert_eq!(value(&v, HeuristicKind::Blind), Some(1));
    // hadd counts (at v d) once for the unload: 1 (load) + 3 (drive chain) + 1.
    assert_eq!(value(&v, HeuristicKind::Add), Some(5));
    // Two parcels: hadd double-counts the shared drives, hFF does not.
    let v = evaluate_all("(lies x d) (lies y a)");
    let (ff, add, max, lmcut) = (
        value(&v, HeuristicKind::Ff).unwrap(),
        value(&v, HeuristicKind::Add).unwrap(),
        value(&v, HeuristicKind::Max).unwrap(),
        value(&v, HeuristicKind::Lmcut).unwrap(),
    );
    assert!(add > ff, "hadd {add} should exceed hFF {ff}");
    assert!(max <= lmcut, "LM-cut {lmcut} dominates hmax {max}");
    // Relaxed, the van stays at a while it drives on: load x, 3 drives, unload x, load y at c,
    // unload y at a.
    assert_eq!(ff, 7);
}

#[test]
fn goal_states_are_zero_and_dead_ends_are_none() {
    let v = evaluate_all("(lies x a)");
    for (k, h) in v {
        assert_eq!(h, Some(0), "{k} in a goal state");
    }
    // A parcel can never reach an unconnected place.
    let d = LOGISTICS;
    let p = "(define (problem p) (:domain post) (:objects a b z - place x - parcel v - van)
      (:init (at v a) (road a b) (road b a) (lies x a) (lies x z)) (:goal (in x v)))";
    let (lifted, _) = parse_task(&SourceFile::new("d", d), &SourceFile::new("p", p)).unwrap();
    let g = ground(&lifted);
    let view = SearchTask::new(&g);
    // A state where the van is nowhere: nothing can be loaded.
    let stranded = pack(
        &g.init
            .iter()
            .copied()
            .filter(|&f| !g.facts[f as usize].starts_with("(at "))
            .collect::<Vec<_>>(),
        view.words(),
    );
    for k in [
        HeuristicKind::Ff,
        HeuristicKind::Add,
        HeuristicKind::Max,
        HeuristicKind::Lmcut,
    ] {
        assert_eq!(
            k.build(&view).evaluate(&stranded),
            None,
            "{k} detects the dead end"
        );
    }
}

#[test]
fn preferred_operators_are_applicable_relaxed_plan_actions() {
    let (lifted, _) = parse_task(
        &SourceFile::new("d", LOGISTICS),
        &SourceFile::new("p", problem("(lies x d) (lies y a)")),
    )
    .unwrap();
    let g = ground(&lifted);
    let view = SearchTask::new(&g);
    let mut h = FfHeuristic::new(&view);
    let init = view.initial_state();
    h.evaluate(&init).unwrap();
    let mut preferred = Vec::new();
    h.preferred(&mut preferred);
    assert!(!preferred.is_empty());
    for &a in &preferred {
        assert!(
            view.is_applicable(a as usize, &init),
            "{} is not applicable",
            g.actions[a as usize].name
        );
    }
}

#[test]
fn admissible_heuristics_find_the_same_optimal_length() {
    for goal in [
        "(lies x d)",
        "(lies x d) (lies y a)",
        "(lies y b) (in x v)",
        "(lies x c) (lies y d)",
    ] {
        let (lifted, _) = parse_task(
            &SourceFile::new("d", LOGISTICS),
            &SourceFile::new("p", problem(goal)),
        )
        .unwrap();
        let lengths: Vec<usize> = [
            HeuristicKind::Max,
            HeuristicKind::Lmcut,
            HeuristicKind::Blind,
        ]
        .iter()
        .map(|&k| solve(&lifted, Algorithm::Astar, k, &SearchOptions::default()).length)
        .collect();
        assert!(
            lengths.windows(2).all(|w| w[0] == w[1]),
            "{goal}: {lengths:?}"
        );
        // LM-cut never exceeds the optimum at the initial state.
        let g = ground(&lifted);
        let view = SearchTask::new(&g);
        let h0 = LmCut::new(&view).evaluate(&view.initial_state()).unwrap();
        assert!(
            h0 as usize <= lengths[0],
            "{goal}: LM-cut {h0} > optimum {}",
            lengths[0]
        );
    }
}
