//! Lazy greedy best-first search with preferred operators (as Fast Downward's
//! `lazy_greedy([ff()], preferred=[ff()])`).
//!
//! *Lazy*: successors are queued with their parent's h and evaluated only when popped, so the
//! many successors that are never popped cost no heuristic evaluation. Two open lists — all
//! successors, and those reached by a preferred operator — are used alternately, choosing the
//! one popped less often; each time a new best h is found, the preferred list gets a boost of
//! 1000 pops. Duplicates are not reopened: GBFS does not promise optimal plans.

use super::memory::SearchMemory;
use super::registry::StateRegistry;
use super::{
    extract_plan, Found, Outcome, SearchOptions, SearchResult, SearchStats, SearchTask, Trace,
    Watchdog,
};
use crate::heuristic::Heuristic;
use std::cmp::Reverse;

const BOOST: i64 = 1000;

/// Runs lazy GBFS on `task`.
///
/// ```
/// use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
/// use plahx_core::search::{gbfs, SearchOptions, SearchTask};
/// use plahx_core::heuristic::HeuristicKind;
/// let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) \
///     (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) \
///        :effect (and (at ?y) (not (at ?x)))))");
/// let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c) \
///     (:init (at a) (link a b) (link b c) (link b a)) (:goal (at c)))");
/// let g = ground(&parse_task(&d, &p).unwrap().0);
/// let view = SearchTask::new(&g);
/// let mut h = HeuristicKind::Ff.build(&view);
/// let opts = SearchOptions { preferred_operators: true, ..Default::default() };
/// assert_eq!(gbfs(&view, h.as_mut(), &opts).plan().unwrap().len(), 2);
/// ```
pub fn gbfs(task: &SearchTask, h: &mut dyn Heuristic, options: &SearchOptions) -> SearchResult {
    gbfs_in(task, h, options, &mut SearchMemory::default())
}

/// [`gbfs`] in `memory`'s buffers (see [`SearchMemory`]): the same search, without the
/// allocations when `memory` has served a search of this size before.
pub fn gbfs_in(
    task: &SearchTask,
    h: &mut dyn Heuristic,
    options: &SearchOptions,
    memory: &mut SearchMemory,
) -> SearchResult {
    let started = std::time::Instant::now();
    let mut watchdog = Watchdog::new(options);
    let mut stats = SearchStats::default();
    memory.reset(task, options.record_expanded_ops);
    // Open-list entries: (h of parent, insertion order) → (parent id, action).
    let SearchMemory {
        registry,
        successors,
        trace,
        g_of,
        parent,
        op,
        dead_ends,
        lists,
        current,
        next,
        parent_state,
        applicable,
        preferred,
        is_preferred,
        ..
    } = memory;
    let mut priority: [i64; 2] = [0, 0];
    let mut seq: u64 = 0;
    let mut best_h = u32::MAX;

    // The state of lowest finite h, the deepest of them on a plateau (state 0 until one is
    // finite): where the search got furthest, whose missing successors growth reads.
    let mut closest: u32 = 0;
    // With a cost bound (f_global), states with g + h ≥ bound are dropped: bounded-cost
    // greedy search, which may only return a plan cheaper than the bound.
    let bound = || -> u32 { options.bound.as_ref().map_or(u32::MAX, |b| b.get()) };
    let mut pruned_any = false;
    let finish = |outcome: Outcome,
                  stats: SearchStats,
                  registry: &StateRegistry,
                  trace: &Trace,
                  closest: u32,
                  dead_ends: &[u32]| {
        let found = Found {
            registry,
            closest,
            dead_ends,
        };
        trace.finish(task, outcome, stats, started, options.keep_closest, found)
    };

    task.initial_state_into(current);
    // The state to expand: (id, parent, action) — the initial state first.
    let mut pending: Option<(u32, u32)> = None;
    loop {
        // Materialise the state of the popped entry (or the initial state).
        let (id, is_new) = match pending {
            None => registry.insert(current),
            Some((par, a)) => {
                parent_state.copy_from_slice(registry.get(par));
                task.apply_into(a as usize, parent_state, next);
                stats.generated += 1;
                std::mem::swap(current, next);
                registry.insert(current)
            }
        };
        let mut expand = false;
        if is_new {
            let (g, par, a) = match pending {
                None => (0, 0, u32::MAX),
                Some((par, a)) => (g_of[par as usize] + task.cost(a as usize), par, a),
            };
            g_of.push(g);
            parent.push(par);
            op.push(a);
            let hv = h.evaluate(current);
            stats.evaluated += 1;
            if pending.is_none() {
                stats.initial_h = hv;
            }
            match hv {
                None => {
                    stats.dead_ends += 1;
                    if options.keep_closest && dead_ends.len() < super::DEAD_END_SAMPLE {
                        dead_ends.push(id);
                    }
                }
                Some(hv) if g.saturating_add(hv) >= bound() => {
                    stats.pruned_by_bound += 1;
                    pruned_any = true;
                }
                Some(hv) => {
                    if super::is_closer(hv, g, stats.min_h, g_of[closest as usize]) {
                        stats.min_h = Some(hv);
                        closest = id;
                    }
                    if task.is_goal(current) {
                        let plan = extract_plan(task, parent, op, id);
                        if let Some(b) = &options.bound {
                            b.offer(g);
                        }
                        return finish(
                            Outcome::Solved { plan, cost: g },
                            stats,
                            registry,
                            trace,
                            closest,
                            dead_ends,
                        );
                    }
                    if hv < best_h {
                        best_h = hv;
                        if options.preferred_operators {
                            priority[1] -= BOOST;
                        }
                    }
                    if let Some(stop) = watchdog.check(stats.expanded, || {
                        registry.bytes()
                            + g_of.capacity() * 12
                            + (lists[0].len() + lists[1].len()) * 24
                    }) {
                        return finish(stop, stats, registry, trace, closest, dead_ends);
                    }
                    stats.expanded += 1;
                    if a != u32::MAX {
                        trace.expanded_via(a);
                    }
                    expand = true;
                    successors.applicable(task, current, applicable);
                    if options.preferred_operators {
                        h.preferred(preferred);
                        for &p in preferred.iter() {
                            is_preferred[p as usize] = true;
                        }
                    }
                    for &a in applicable.iter() {
                        trace.applied.insert(a);
                        seq += 1;
                        lists[0].push(Reverse((hv, seq, id, a)));
                        if is_preferred[a as usize] {
                            lists[1].push(Reverse((hv, seq, id, a)));
                        }
                    }
                    for &p in preferred.iter() {
                        is_preferred[p as usize] = false;
                    }
                }
            }
        }
        let _ = expand;
        // Pop the next entry from the less-used non-empty list.
        let choice = match (lists[0].is_empty(), lists[1].is_empty()) {
            (true, true) => {
                let outcome = if pruned_any {
                    Outcome::BoundExhausted
                } else {
                    Outcome::Exhausted
                };
                return finish(outcome, stats, registry, trace, closest, dead_ends);
            }
            (false, true) => 0,
            (true, false) => 1,
            (false, false) => usize::from(priority[1] < priority[0]),
        };
        priority[choice] += 1;
        let Reverse((_, _, par, a)) = lists[choice].pop().unwrap();
        pending = Some((par, a));
    }
}
