//! Heuristic state-space search over a [`SearchTask`] view.
//!
//! - [`registry`]: packed states and the state registry;
//! - [`successor`]: the successor generator;
//! - [`task`]: the (possibly action-restricted) search view of a ground task;
//! - [`astar`]: A* with reopening and an external bound shared between concurrent searches;
//! - [`gbfs`]: lazy greedy best-first search with preferred operators.

pub mod astar;
pub mod elimination;
pub mod gbfs;
pub mod memory;
pub mod registry;
pub mod successor;
pub mod task;

pub use astar::{astar, astar_in};
pub use elimination::eliminate_redundant_actions;
pub use gbfs::{gbfs, gbfs_in};
pub use memory::SearchMemory;
pub use task::{SearchTask, ViewParts};

use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A cost bound shared by concurrent searches (the paper's f_global): nodes with f ≥ bound
/// are not expanded, and a plan of cost c lowers the bound to c.
///
/// ```
/// use plahx_core::search::SharedBound;
/// let b = SharedBound::unbounded();
/// assert!(b.offer(12));
/// assert!(!b.offer(15));
/// assert_eq!(b.get(), 12);
/// ```
#[derive(Clone, Debug)]
pub struct SharedBound(Arc<AtomicU32>);

impl SharedBound {
    pub fn unbounded() -> SharedBound {
        SharedBound(Arc::new(AtomicU32::new(u32::MAX)))
    }

    pub fn new(value: u32) -> SharedBound {
        SharedBound(Arc::new(AtomicU32::new(value)))
    }

    #[inline]
    pub fn get(&self) -> u32 {
        self.0.load(Ordering::Relaxed)
    }

    /// Lowers the bound to `cost` if that is lower; returns whether it was.
    pub fn offer(&self, cost: u32) -> bool {
        self.0.fetch_min(cost, Ordering::AcqRel) > cost
    }
}

/// Which resource limit stopped a search.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LimitKind {
    Time,
    Nodes,
    Memory,
}

/// Resource limits of one search. `None` means unlimited.
#[derive(Clone, Debug, Default)]
pub struct Limits {
    pub time: Option<Duration>,
    /// Maximum number of expansions.
    pub expansions: Option<u64>,
    /// Approximate bytes of search memory (registry, per-state data, open list).
    pub memory_bytes: Option<usize>,
}

/// Everything a search takes besides the task and heuristic.
#[derive(Clone, Debug, Default)]
pub struct SearchOptions {
    pub limits: Limits,
    /// The shared f_global bound (A* only).
    pub bound: Option<SharedBound>,
    /// Set from outside (Ctrl-C, a coordinator) to stop the search.
    pub cancel: Option<Arc<AtomicBool>>,
    /// Use the heuristic's preferred operators (GBFS only).
    pub preferred_operators: bool,
    /// Report the actions that generated expanded states ([`SearchResult::expanded_ops`]).
    pub record_expanded_ops: bool,
    /// Report the evaluated state of lowest h ([`SearchResult::closest`]) and the first
    /// dead ends met ([`SearchResult::dead_ends`]).
    pub keep_closest: bool,
}

/// How a search ended.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Outcome {
    /// A plan, as global action indices, with its cost.
    Solved {
        plan: Vec<u32>,
        cost: u32,
    },
    /// Every reachable state was expanded and none is a goal. This proves unsolvability only
    /// when the view holds every action.
    Exhausted,
    /// The search space under the shared bound is exhausted: no plan cheaper than the bound.
    BoundExhausted,
    Limit(LimitKind),
    Cancelled,
}

/// Counters of one search.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SearchStats {
    pub expanded: u64,
    pub generated: u64,
    pub evaluated: u64,
    pub reopened: u64,
    pub dead_ends: u64,
    /// Nodes not expanded or not queued because f ≥ bound.
    pub pruned_by_bound: u64,
    /// Distinct actions applied in expanded nodes (the paper's effective search space |Ā|).
    pub distinct_applied_actions: usize,
    pub registered_states: usize,
    pub initial_h: Option<u32>,
    /// The lowest h of any evaluated state (how close the search got to a goal).
    pub min_h: Option<u32>,
    pub seconds: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchResult {
    pub outcome: Outcome,
    pub stats: SearchStats,
    /// Global indices of the actions that generated an expanded state, ascending (only with
    /// [`SearchOptions::record_expanded_ops`]).
    pub expanded_ops: Vec<u32>,
    /// The evaluated state of lowest finite h, of greatest g among those (the first of them
    /// at equal g; the initial state if no h was finite), packed (only with
    /// [`SearchOptions::keep_closest`]): where a failed search got closest to the goal, and
    /// on a plateau of h (Hanoi's hFF never falls below h(s_I) in a subspace) furthest
    /// from s_I.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closest: Option<Vec<u64>>,
    /// The first [`DEAD_END_SAMPLE`] dead ends the heuristic reported, packed (only with
    /// [`SearchOptions::keep_closest`]). In a restricted view these are where the missing
    /// actions show.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub dead_ends: Vec<Vec<u64>>,
}

/// Whether a state of heuristic value `h` at depth `g` replaces the closest state so far
/// (lowest h `min_h`, at depth `closest_g`): lower h, or equal h deeper
/// ([`SearchResult::closest`]).
#[inline]
pub(crate) fn is_closer(h: u32, g: u32, min_h: Option<u32>, closest_g: u32) -> bool {
    match min_h {
        None => true,
        Some(m) => h < m || (h == m && g > closest_g),
    }
}

/// How many dead ends [`SearchOptions::keep_closest`] keeps.
pub const DEAD_END_SAMPLE: usize = 8;

impl SearchResult {
    pub fn plan(&self) -> Option<&[u32]> {
        match &self.outcome {
            Outcome::Solved { plan, .. } => Some(plan),
            _ => None,
        }
    }
}

/// Checks time, memory and cancellation every few hundred expansions.
pub(crate) struct Watchdog<'o> {
    start: Instant,
    options: &'o SearchOptions,
    countdown: u32,
}

impl<'o> Watchdog<'o> {
    const PERIOD: u32 = 256;

    pub(crate) fn new(options: &'o SearchOptions) -> Self {
        Watchdog {
            start: Instant::now(),
            options,
            // The first expansion checks everything, so a search started cancelled stops at once.
            countdown: 1,
        }
    }

    /// Called once per expansion with the running expansion count and a memory estimate.
    #[inline]
    pub(crate) fn check(
        &mut self,
        expanded: u64,
        memory: impl FnOnce() -> usize,
    ) -> Option<Outcome> {
        if let Some(max) = self.options.limits.expansions {
            if expanded >= max {
                return Some(Outcome::Limit(LimitKind::Nodes));
            }
        }
        self.countdown -= 1;
        if self.countdown > 0 {
            return None;
        }
        self.countdown = Self::PERIOD;
        if let Some(c) = &self.options.cancel {
            if c.load(Ordering::Relaxed) {
                return Some(Outcome::Cancelled);
            }
        }
        if let Some(t) = self.options.limits.time {
            if self.start.elapsed() >= t {
                return Some(Outcome::Limit(LimitKind::Time));
            }
        }
        if let Some(m) = self.options.limits.memory_bytes {
            if memory() >= m {
                return Some(Outcome::Limit(LimitKind::Memory));
            }
        }
        None
    }
}

/// Follows parent pointers from `goal` back to the initial state (id 0).
pub(crate) fn extract_plan(task: &SearchTask, parent: &[u32], op: &[u32], goal: u32) -> Vec<u32> {
    let mut plan = Vec::new();
    let mut s = goal;
    while s != 0 {
        plan.push(task.global_action(op[s as usize] as usize));
        s = parent[s as usize];
    }
    plan.reverse();
    plan
}

/// What a search remembers about the actions it used.
/// What a finished search hands [`Trace::finish`]: its states, the first of lowest finite h,
/// and the dead ends.
pub(crate) struct Found<'a> {
    pub registry: &'a registry::StateRegistry,
    pub closest: u32,
    pub dead_ends: &'a [u32],
}

#[derive(Default)]
pub(crate) struct Trace {
    pub(crate) applied: ActionSet,
    expanded_ops: Option<ActionSet>,
}

impl Trace {
    /// Empties the trace for a search over `actions` local actions; `record_expanded_ops`
    /// also records the actions that generated expanded states.
    pub(crate) fn reset(&mut self, actions: usize, record_expanded_ops: bool) {
        self.applied.reset(actions);
        match (&mut self.expanded_ops, record_expanded_ops) {
            (Some(e), true) => e.reset(actions),
            (e, true) => *e = Some(ActionSet::new(actions)),
            (e, false) => *e = None,
        }
    }

    #[inline]
    pub(crate) fn expanded_via(&mut self, local_action: u32) {
        if let Some(e) = &mut self.expanded_ops {
            e.insert(local_action);
        }
    }

    /// [`Trace::result`] with the registry's size and the elapsed time in the stats and, with
    /// `keep_closest`, the closest state and the dead ends the search met (subspace growth
    /// reads them).
    pub(crate) fn finish(
        &self,
        task: &SearchTask,
        outcome: Outcome,
        mut stats: SearchStats,
        started: std::time::Instant,
        keep_closest: bool,
        found: Found<'_>,
    ) -> SearchResult {
        stats.registered_states = found.registry.len();
        stats.seconds = started.elapsed().as_secs_f64();
        let mut r = self.result(task, outcome, stats);
        if keep_closest && !found.registry.is_empty() {
            r.closest = Some(found.registry.get(found.closest).to_vec());
            r.dead_ends = found
                .dead_ends
                .iter()
                .map(|&d| found.registry.get(d).to_vec())
                .collect();
        }
        r
    }

    pub(crate) fn result(
        &self,
        task: &SearchTask,
        outcome: Outcome,
        mut stats: SearchStats,
    ) -> SearchResult {
        stats.distinct_applied_actions = self.applied.count();
        let expanded_ops = self
            .expanded_ops
            .as_ref()
            .map(|e| {
                e.members()
                    .map(|a| task.global_action(a as usize))
                    .collect()
            })
            .unwrap_or_default();
        SearchResult {
            outcome,
            stats,
            expanded_ops,
            closest: None,
            dead_ends: Vec::new(),
        }
    }
}

/// A bitset over local action indices.
#[derive(Default)]
pub(crate) struct ActionSet(Vec<u64>);

impl ActionSet {
    pub(crate) fn new(n: usize) -> Self {
        ActionSet(vec![0; n.div_ceil(64)])
    }
    #[inline(always)]
    pub(crate) fn insert(&mut self, a: u32) {
        self.0[(a >> 6) as usize] |= 1 << (a & 63);
    }
    pub(crate) fn count(&self) -> usize {
        self.0.iter().map(|w| w.count_ones() as usize).sum()
    }
    pub(crate) fn members(&self) -> impl Iterator<Item = u32> + '_ {
        self.0.iter().enumerate().flat_map(|(w, &word)| {
            (0..64)
                .filter(move |b| word >> b & 1 == 1)
                .map(move |b| w as u32 * 64 + b)
        })
    }
}

#[cfg(test)]
mod tests;
