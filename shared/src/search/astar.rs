//! A* with an external bound, the local search of every PLAHX subspace.
//!
//! Eager evaluation: a state's h is computed once, when it is first generated, and stored with
//! it. The open list is a binary heap ordered by (f, h, state id): lowest f first, ties toward
//! lower h, then first-generated (FIFO), so runs are deterministic. Entries are never removed
//! in place; an entry whose f no longer matches the state's current g + h is stale and skipped.
//! With an inadmissible heuristic such as hFF a closed state can be reached again on a cheaper
//! path; it is then reopened (as Fast Downward's `astar` does by default).
//!
//! The shared [`SharedBound`](super::SharedBound) f_global prunes: a successor with
//! g + h ≥ f_global is not queued, and because the heap pops in f order, the search stops as
//! soon as the best open f reaches the bound. A plan found lowers the bound to its cost, so
//! concurrent searches only look for cheaper plans.

use super::memory::SearchMemory;
use super::registry::StateRegistry;
use super::{
    extract_plan, Found, Outcome, SearchOptions, SearchResult, SearchStats, SearchTask, Trace,
    Watchdog,
};
use crate::heuristic::Heuristic;
use std::cmp::Reverse;

const DEAD: u32 = u32::MAX;

/// Runs A* on `task` with heuristic `h`.
///
/// ```
/// use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
/// use plahx_core::search::{astar, Outcome, SearchOptions, SearchTask};
/// use plahx_core::heuristic::HeuristicKind;
/// let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) \
///     (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) \
///        :effect (and (at ?y) (not (at ?x)))))");
/// let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c) \
///     (:init (at a) (link a b) (link b c)) (:goal (at c)))");
/// let g = ground(&parse_task(&d, &p).unwrap().0);
/// let view = SearchTask::new(&g);
/// let mut h = HeuristicKind::Ff.build(&view);
/// let r = astar(&view, h.as_mut(), &SearchOptions::default());
/// let Outcome::Solved { plan, cost } = r.outcome else { panic!() };
/// assert_eq!(cost, 2);
/// assert_eq!(g.actions[plan[0] as usize].name, "(go a b)");
/// ```
pub fn astar(task: &SearchTask, h: &mut dyn Heuristic, options: &SearchOptions) -> SearchResult {
    astar_in(task, h, options, &mut SearchMemory::default())
}

/// [`astar`] in `memory`'s buffers (see [`SearchMemory`]): the same search, without the
/// allocations when `memory` has served a search of this size before.
pub fn astar_in(
    task: &SearchTask,
    h: &mut dyn Heuristic,
    options: &SearchOptions,
    memory: &mut SearchMemory,
) -> SearchResult {
    let started = std::time::Instant::now();
    let mut watchdog = Watchdog::new(options);
    let mut stats = SearchStats::default();
    memory.reset(task, options.record_expanded_ops);
    let SearchMemory {
        registry,
        successors,
        trace,
        g_of,
        h_of,
        parent,
        op,
        closed,
        dead_ends,
        open,
        current,
        next,
        applicable,
        ..
    } = memory;
    let bound = || -> u32 { options.bound.as_ref().map_or(u32::MAX, |b| b.get()) };
    let key = |g: u32, h: u32| ((g as u64 + h as u64) << 32) | h as u64;

    task.initial_state_into(current);
    registry.insert(current);
    let h0 = h.evaluate(current);
    stats.evaluated += 1;
    stats.initial_h = h0;
    stats.min_h = h0;
    g_of.push(0);
    h_of.push(h0.unwrap_or(DEAD));
    parent.push(0);
    op.push(u32::MAX);
    closed.push(false);
    // The state of lowest finite h, the deepest of them on a plateau (state 0 until one is
    // finite).
    let mut closest: u32 = 0;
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
    let Some(h0) = h0 else {
        stats.dead_ends += 1;
        return finish(
            Outcome::Exhausted,
            stats,
            registry,
            trace,
            closest,
            dead_ends,
        );
    };
    if h0 >= bound() {
        stats.pruned_by_bound += 1;
        return finish(
            Outcome::BoundExhausted,
            stats,
            registry,
            trace,
            closest,
            dead_ends,
        );
    }
    open.push(Reverse((key(0, h0), 0)));

    let mut pruned_any = false;
    while let Some(Reverse((k, id))) = open.pop() {
        let s = id as usize;
        let (g, hs) = (g_of[s], h_of[s]);
        if closed[s] || k != key(g, hs) {
            continue;
        }
        let f = g + hs;
        if f >= bound() {
            stats.pruned_by_bound += 1 + open.len() as u64;
            return finish(
                Outcome::BoundExhausted,
                stats,
                registry,
                trace,
                closest,
                dead_ends,
            );
        }
        closed[s] = true;
        current.copy_from_slice(registry.get(id));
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
        let wd = watchdog.check(stats.expanded, || {
            registry.bytes() + g_of.capacity() * 17 + open.capacity() * 16
        });
        if let Some(stop) = wd {
            return finish(stop, stats, registry, trace, closest, dead_ends);
        }
        stats.expanded += 1;
        if s != 0 {
            trace.expanded_via(op[s]);
        }
        successors.applicable(task, current, applicable);
        for &a in applicable.iter() {
            trace.applied.insert(a);
            task.apply_into(a as usize, current, next);
            stats.generated += 1;
            let new_g = g + task.cost(a as usize);
            let (sid, is_new) = registry.insert(next);
            let t = sid as usize;
            if is_new {
                let hv = h.evaluate(next);
                stats.evaluated += 1;
                g_of.push(new_g);
                parent.push(id);
                op.push(a);
                closed.push(false);
                match hv {
                    None => {
                        h_of.push(DEAD);
                        stats.dead_ends += 1;
                        if options.keep_closest && dead_ends.len() < super::DEAD_END_SAMPLE {
                            dead_ends.push(sid);
                        }
                    }
                    Some(hv) => {
                        h_of.push(hv);
                        if super::is_closer(hv, new_g, stats.min_h, g_of[closest as usize]) {
                            stats.min_h = Some(hv);
                            closest = sid;
                        }
                        if new_g.saturating_add(hv) >= bound() {
                            stats.pruned_by_bound += 1;
                            pruned_any = true;
                        } else {
                            open.push(Reverse((key(new_g, hv), sid)));
                        }
                    }
                }
            } else if h_of[t] != DEAD && new_g < g_of[t] {
                if closed[t] {
                    stats.reopened += 1;
                    closed[t] = false;
                }
                g_of[t] = new_g;
                parent[t] = id;
                op[t] = a;
                if new_g.saturating_add(h_of[t]) >= bound() {
                    stats.pruned_by_bound += 1;
                    pruned_any = true;
                } else {
                    open.push(Reverse((key(new_g, h_of[t]), sid)));
                }
            }
        }
    }
    let outcome = if pruned_any {
        Outcome::BoundExhausted
    } else {
        Outcome::Exhausted
    };
    finish(outcome, stats, registry, trace, closest, dead_ends)
}
