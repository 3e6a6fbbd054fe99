//! The memory of a search, kept from one search to the next.
//!
//! A search needs a state registry (arena and hash table), per-state arrays (g, h, parent,
//! action, closed), open lists, a successor generator and a few scratch states. One search on
//! a large task allocates them once and the cost vanishes in its expansions. The population
//! runs thousands of searches on small subspaces, where a search is a handful of expansions
//! and building these arrays cost more than the search itself. A thread that owns a
//! `SearchMemory` hands it to [`astar_in`](super::astar::astar_in) or
//! [`gbfs_in`](super::gbfs::gbfs_in), which clear it and reuse its capacity: after the first
//! few searches, a search allocates only when it outgrows every earlier one.
//!
//! Nothing in it carries over between searches but capacity: each search starts from
//! [`SearchMemory::reset`], so results do not depend on what ran before.

use super::registry::StateRegistry;
use super::successor::SuccessorGenerator;
use super::{ActionSet, SearchTask, Trace};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// A GBFS open-list entry: (h of parent, insertion order, parent id, action).
pub(super) type GbfsEntry = Reverse<(u32, u64, u32, u32)>;

/// Reusable buffers of [`astar_in`](super::astar::astar_in) and
/// [`gbfs_in`](super::gbfs::gbfs_in).
///
/// ```
/// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
/// use plahx_core::heuristic::HeuristicKind;
/// use plahx_core::search::{astar, astar_in, SearchMemory, SearchOptions, SearchTask};
/// # let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) :effect (and (at ?y) (not (at ?x)))))");
/// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c) (:init (at a) (link a b) (link b c)) (:goal (at c)))");
/// let g = ground(&parse_task(&d, &p).unwrap().0);
/// let view = SearchTask::new(&g);
/// let mut memory = SearchMemory::default();
/// for _ in 0..3 {
///     let mut h = HeuristicKind::Ff.build(&view);
///     let again = astar_in(&view, h.as_mut(), &SearchOptions::default(), &mut memory);
///     let mut h = HeuristicKind::Ff.build(&view);
///     let fresh = astar(&view, h.as_mut(), &SearchOptions::default());
///     assert_eq!((again.plan(), again.stats.expanded), (fresh.plan(), fresh.stats.expanded));
/// }
/// ```
#[derive(Default)]
pub struct SearchMemory {
    pub(super) registry: StateRegistry,
    pub(super) successors: SuccessorGenerator,
    pub(super) trace: Trace,
    pub(super) g_of: Vec<u32>,
    pub(super) h_of: Vec<u32>,
    pub(super) parent: Vec<u32>,
    pub(super) op: Vec<u32>,
    pub(super) closed: Vec<bool>,
    pub(super) dead_ends: Vec<u32>,
    pub(super) open: BinaryHeap<Reverse<(u64, u32)>>,
    pub(super) lists: [BinaryHeap<GbfsEntry>; 2],
    pub(super) current: Vec<u64>,
    pub(super) next: Vec<u64>,
    pub(super) parent_state: Vec<u64>,
    pub(super) applicable: Vec<u32>,
    pub(super) preferred: Vec<u32>,
    pub(super) is_preferred: Vec<bool>,
}

impl SearchMemory {
    /// Empties every buffer and prepares it for a search of `task` with `options`' tracing.
    pub(super) fn reset(&mut self, task: &SearchTask, record_expanded_ops: bool) {
        let words = task.words();
        self.registry.reset(words);
        self.successors.rebuild(task);
        self.trace.reset(task.num_actions(), record_expanded_ops);
        for v in [
            &mut self.g_of,
            &mut self.h_of,
            &mut self.parent,
            &mut self.op,
            &mut self.dead_ends,
            &mut self.applicable,
            &mut self.preferred,
        ] {
            v.clear();
        }
        self.closed.clear();
        self.open.clear();
        self.lists.iter_mut().for_each(BinaryHeap::clear);
        for s in [&mut self.current, &mut self.next, &mut self.parent_state] {
            s.clear();
            s.resize(words, 0);
        }
        self.is_preferred.clear();
        self.is_preferred.resize(task.num_actions(), false);
    }
}

impl ActionSet {
    /// Empties the set and sizes it for `n` actions.
    pub(crate) fn reset(&mut self, n: usize) {
        self.0.clear();
        self.0.resize(n.div_ceil(64), 0);
    }
}
