//! Local search inside one subspace A^(i) ∪ critical: A* + hFF pruned by f_global (the
//! paper), or lazy GBFS + hFF with preferred operators, bounded by f_global when there is
//! one (`LocalSearch::algorithm` chooses); the precondition conflicts it observes; and, when
//! asked, the actions a failed search's closest state is missing or a plan's neighbourhood
//! (`growth.rs`).

use super::config::LocalAlgorithm;
use super::conflicts::ConflictEvent;
use super::growth::{missing_actions, plan_neighbourhood};
use super::workspace::{ff_in, LocalParts, LocalWorkspace};
use crate::ground::GroundTask;
use crate::search::{
    astar_in, gbfs_in, Outcome, SearchOptions, SearchStats, SearchTask, SharedBound,
};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

/// How good a subspace proved to be; lower is better. Ordered: solved before unsolved, then
/// by plan cost (solved) or by the lowest h reached (unsolved), then by subspace size.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Fitness {
    pub unsolved: bool,
    /// Plan cost if solved, else the lowest h the search reached (u32::MAX: a dead end).
    pub score: u32,
    pub subspace: u32,
}

impl Default for Fitness {
    fn default() -> Self {
        Fitness::UNKNOWN
    }
}

impl Fitness {
    /// The fitness of a member never evaluated.
    pub const UNKNOWN: Fitness = Fitness {
        unsolved: true,
        score: u32::MAX,
        subspace: u32::MAX,
    };
}

/// The result of one local search.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LocalResult {
    /// A plan (global action indices) and its cost, if the subspace holds one under the bound.
    pub plan: Option<(Vec<u32>, u32)>,
    pub fitness: Fitness,
    pub subspace_size: usize,
    pub stats: SearchStats,
    /// Stopped from outside (Ctrl-C, the run's clock): the result says nothing about the
    /// subspace.
    pub interrupted: bool,
    /// Precondition conflicts the search observed (empty when the recorder is off).
    pub events: Vec<ConflictEvent>,
    /// With [`LocalLimits::grow`], ascending: for a failed search, the actions the relaxed
    /// plan from its closest state needs and the subspace lacks; for a plan, the actions
    /// applicable along it that the subspace lacks (the detours this search could not take).
    pub wanted: Vec<u32>,
}

/// The limits and switches of one local search.
#[derive(Clone, Debug)]
pub struct LocalLimits {
    /// Expansion budget.
    pub expansions: u64,
    /// Wall-clock time left in the run.
    pub time: Option<Duration>,
    /// Set from outside to stop at once.
    pub cancel: Arc<AtomicBool>,
    /// Report the precondition conflicts met.
    pub observe_conflicts: bool,
    /// The search algorithm ([`LocalSearch::algorithm`](super::LocalSearch::algorithm)).
    pub algorithm: LocalAlgorithm,
    /// Name the actions a failed search's closest state is missing, or a plan's neighbourhood.
    pub grow: bool,
}

/// Searches `subspace` (global action indices, ascending) under `bound`: A* + hFF, or with
/// [`LocalAlgorithm::Gbfs`], lazy GBFS + hFF with preferred operators that drops states with
/// g + h ≥ `bound`.
///
/// ```
/// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
/// use plahx_core::plahx::{local_search, LocalLimits, LocalWorkspace};
/// use plahx_core::search::{SearchTask, SharedBound};
/// # let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) :effect (and (at ?y) (not (at ?x)))))");
/// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c) (:init (at a) (link a b) (link b c)) (:goal (at c)))");
/// let g = ground(&parse_task(&d, &p).unwrap().0);
/// let limits = LocalLimits { expansions: 100, time: None, cancel: Default::default(),
///     observe_conflicts: false, algorithm: Default::default(), grow: false };
/// let all: Vec<u32> = (0..g.actions.len() as u32).collect();
/// let view = SearchTask::new(&g);
/// let mut workspace = LocalWorkspace::new(&view);
/// let unbounded = local_search(&g, &all, &SharedBound::unbounded(), &limits, &mut workspace);
/// assert_eq!(unbounded.fitness.score, 2);
/// let pruned = local_search(&g, &all, &SharedBound::new(2), &limits, &mut workspace);
/// assert!(pruned.plan.is_none()); // f ≥ f_global pruned
/// ```
pub fn local_search(
    task: &GroundTask,
    subspace: &[u32],
    bound: &SharedBound,
    limits: &LocalLimits,
    workspace: &mut LocalWorkspace,
) -> LocalResult {
    let parts = &mut workspace.local;
    let view = SearchTask::restricted_in(task, subspace, std::mem::take(&mut parts.view));
    let mut h = ff_in(&view, parts);
    let observe_conflicts = limits.observe_conflicts;
    let greedy = limits.algorithm == LocalAlgorithm::Gbfs;
    let options = SearchOptions {
        limits: crate::search::Limits {
            expansions: Some(limits.expansions),
            time: limits.time,
            ..Default::default()
        },
        bound: Some(bound.clone()),
        cancel: Some(limits.cancel.clone()),
        preferred_operators: greedy,
        record_expanded_ops: observe_conflicts,
        keep_closest: limits.grow,
    };
    let r = if greedy {
        gbfs_in(&view, &mut h, &options, &mut parts.search)
    } else {
        astar_in(&view, &mut h, &options, &mut parts.search)
    };
    // The heuristic borrows the view: its memory goes back first.
    parts.ff = h.into_parts();
    parts.view = view.into_parts();
    let events = if observe_conflicts {
        conflicts_in(task, subspace, &r.expanded_ops, parts)
    } else {
        Vec::new()
    };
    let plan = match &r.outcome {
        Outcome::Solved { plan, cost } => {
            bound.offer(*cost);
            Some((plan.clone(), *cost))
        }
        _ => None,
    };
    let interrupted = matches!(
        r.outcome,
        Outcome::Cancelled | Outcome::Limit(crate::search::LimitKind::Time)
    );
    let wanted = match &plan {
        _ if !limits.grow || interrupted => Vec::new(),
        Some((steps, _)) => plan_neighbourhood(workspace, subspace, steps),
        None => {
            let states: Vec<&[u64]> = r
                .closest
                .iter()
                .chain(&r.dead_ends)
                .map(Vec::as_slice)
                .collect();
            missing_actions(workspace, subspace, &states)
        }
    };
    let fitness = Fitness {
        unsolved: plan.is_none(),
        score: plan
            .as_ref()
            .map_or(r.stats.min_h.unwrap_or(u32::MAX), |p| p.1),
        subspace: subspace.len() as u32,
    };
    LocalResult {
        plan,
        fitness,
        subspace_size: subspace.len(),
        interrupted,
        stats: r.stats,
        events,
        wanted,
    }
}

/// Precondition conflicts observed by a local search (the paper's "precondition test").
///
/// The local A* extends a partial plan by the actions of its subspace. When it expands a
/// state reached by action a_k, every subspace action b with a precondition that a_k deleted
/// is found inapplicable because of a_k: the pair (b, a_k) conflicts. Each pair is reported
/// once per local search. `expanded_ops` are the actions that generated expanded states.
///
/// ```
/// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
/// use plahx_core::plahx::{search_conflicts, ConflictEvent};
/// # let d = SourceFile::new("d", "(define (domain d) (:predicates (free) (has ?x)) (:action take :parameters (?x) :precondition (free) :effect (and (has ?x) (not (free)))))");
/// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b) (:init (free)) (:goal (and (has a) (has b))))");
/// let g = ground(&parse_task(&d, &p).unwrap().0);
/// let (ta, tb) = (g.action_by_name("(take a)").unwrap(), g.action_by_name("(take b)").unwrap());
/// let events = search_conflicts(&g, &[ta, tb], &[ta]);
/// assert_eq!(events, vec![ConflictEvent::new(ta, tb).unwrap()]); // (take a) deleted (free)
/// ```
pub fn search_conflicts(
    task: &GroundTask,
    subspace: &[u32],
    expanded_ops: &[u32],
) -> Vec<ConflictEvent> {
    conflicts_in(task, subspace, expanded_ops, &mut LocalParts::default())
}

/// [`search_conflicts`] with its scratch in `parts`.
fn conflicts_in(
    task: &GroundTask,
    subspace: &[u32],
    expanded_ops: &[u32],
    parts: &mut LocalParts,
) -> Vec<ConflictEvent> {
    // (fact, subspace action needing it), sorted: one buffer instead of a map of lists.
    let needs = &mut parts.needs;
    needs.clear();
    needs.extend(
        subspace
            .iter()
            .flat_map(|&b| task.actions[b as usize].pre.iter().map(move |&p| (p, b))),
    );
    needs.sort_unstable();
    let deleters = &mut parts.deleters;
    deleters.clear();
    deleters.extend_from_slice(expanded_ops);
    deleters.sort_unstable();
    deleters.dedup();
    let mut out = Vec::new();
    for &k in deleters.iter() {
        for &f in &task.actions[k as usize].del {
            let from = needs.partition_point(|&(p, _)| p < f);
            let needers = needs[from..].iter().take_while(|&&(p, _)| p == f);
            out.extend(needers.filter_map(|&(_, b)| ConflictEvent::new(b, k)));
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}
