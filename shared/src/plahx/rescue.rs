//! Rescue: an island whose population has found no plan for `rescue_after` generations takes
//! one genome from a greedy probe over the whole action set.
//!
//! Directed growth mends a subspace by the actions its closest state's relaxed plan names,
//! one generation at a time. Where a plan needs many actions that no relaxed plan of s_I
//! names (Blocks: every block above another must be put down somewhere first), that takes
//! many generations of failing searches, each spending its whole budget: blocks-15's first
//! plan came in generation 12, after about 100 000 expansions, while our lazy GBFS over all
//! actions finds one in 768. The probe is that GBFS (hFF, preferred operators) with one local
//! budget; its plan, cut by greedy action elimination, becomes the genome of the island's
//! last member. The local search in that subspace then finds a plan (the probe's, or a
//! shorter one inside it), f_global becomes finite, and from there the population improves
//! it with A* and bounded GBFS under f_global, recombination and the plan neighbourhood, as
//! on any other instance. `PlahxReport::probe_cost` says what the probe's plan cost, so
//! what the population added is visible.
//!
//! The probe is a pure function of the ground task and the budget (no clock, no random
//! numbers), so every process of a cluster computes the same genome; it runs at most once per
//! process, and only when some island asks for it. The paper's configuration never rescues
//! (`rescue_after = 0`).

use crate::heuristic::FfHeuristic;
use crate::search::{
    eliminate_redundant_actions, gbfs, Limits, Outcome, SearchOptions, SearchTask,
};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// The plan of a lazy GBFS + hFF with preferred operators over `view` (which holds every
/// action) within `expansions`, without its redundant steps; `None` when the budget, the
/// task or `cancel` ends the search first.
///
/// ```
/// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground, search::SearchTask};
/// use plahx_core::plahx::greedy_probe;
/// # let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) :effect (and (at ?y) (not (at ?x)))))");
/// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c) (:init (at a) (link a b) (link b a) (link b c)) (:goal (at c)))");
/// let g = ground(&parse_task(&d, &p).unwrap().0);
/// let view = SearchTask::new(&g);
/// let plan = greedy_probe(&view, 100, None).unwrap();
/// assert_eq!(plan.len(), 2); // (go a b) (go b c)
/// assert!(greedy_probe(&view, 1, None).is_none()); // one expansion is not enough
/// ```
pub fn greedy_probe(
    view: &SearchTask,
    expansions: u64,
    cancel: Option<Arc<AtomicBool>>,
) -> Option<Vec<u32>> {
    let options = SearchOptions {
        limits: Limits {
            expansions: Some(expansions),
            ..Default::default()
        },
        cancel,
        preferred_operators: true,
        ..SearchOptions::default()
    };
    let mut h = FfHeuristic::new(view);
    match gbfs(view, &mut h, &options).outcome {
        Outcome::Solved { plan, .. } => Some(eliminate_redundant_actions(view, &plan)),
        _ => None,
    }
}

/// Whether an island that just closed generation `generation` under f_global = `bound`, in
/// which no search found a plan (`found_none`), takes the probe's genome: exactly once, after
/// generation `rescue_after` (0 = never), and only while no plan exists anywhere in the run.
///
/// ```
/// use plahx_core::plahx::rescues;
/// assert!(rescues(4, 4, u32::MAX, true));
/// assert!(!rescues(4, 3, u32::MAX, true)); // not yet
/// assert!(!rescues(4, 4, 80, true)); // a plan exists
/// assert!(!rescues(4, 4, u32::MAX, false)); // this generation found one
/// assert!(!rescues(0, 4, u32::MAX, true)); // switched off
/// ```
pub fn rescues(rescue_after: u32, generation: u32, bound: u32, found_none: bool) -> bool {
    rescue_after > 0 && generation == rescue_after && bound == u32::MAX && found_none
}
