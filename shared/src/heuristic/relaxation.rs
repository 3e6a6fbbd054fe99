//! Relaxed exploration: fact costs under the delete relaxation (hadd and hmax).
//!
//! The structure is Fast Downward's `relaxation_heuristic`: actions keep a counter of
//! unsatisfied preconditions, facts keep a cost and a best supporter, and a generalised
//! Dijkstra pops facts in order of cost. Costs are integers and pops are monotone, so the
//! priority queue is a bucket queue (an array of per-cost stacks) instead of a binary heap.
//! Exploration stops as soon as every goal fact has been popped (their costs are final then).
//!
//! Per-evaluation state is reset by copying a template (`unsatisfied`) and filling arrays;
//! nothing is allocated after construction.

use super::Heuristic;
use crate::search::{registry::PackedState, task::Rows, SearchTask};

pub(crate) const INF: u32 = u32::MAX;

/// How precondition costs combine into an action's cost.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Combine {
    /// hadd.
    Sum,
    /// hmax.
    Max,
}

/// A monotone bucket priority queue of fact indices keyed by cost.
///
/// Buckets are intrusive singly-linked lists in one flat entry pool. The pool never grows
/// during an exploration: each fact enters once from the state and at most once per action
/// effect (an action is reached at most once), so its capacity is fixed when the exploration
/// is built and pushes need no capacity check.
#[derive(Default)]
struct BucketQueue {
    /// Per cost: index of the first entry, or `NONE`.
    heads: Vec<u32>,
    /// (fact, next entry) pairs.
    pool: Vec<(u32, u32)>,
    used: usize,
    current: usize,
    highest: usize,
}

const NONE: u32 = u32::MAX;

impl BucketQueue {
    /// Sizes the pool for `capacity` pushes and empties the queue, in the buffers it has.
    fn reserve_exactly(&mut self, capacity: usize) {
        self.heads.clear();
        self.heads.resize(64, NONE);
        self.pool.clear();
        self.pool.resize(capacity.max(1), (0, NONE));
        self.used = 0;
        self.current = 0;
        self.highest = 0;
    }

    #[inline(always)]
    fn push(&mut self, key: u32, value: u32) {
        let k = key as usize;
        if k >= self.heads.len() {
            self.grow(k);
        }
        debug_assert!(k >= self.current && self.used < self.pool.len());
        // SAFETY: `k` is in range (resized above); `used < pool.len()` by the capacity bound
        // in the type's documentation.
        unsafe {
            let head = self.heads.get_unchecked_mut(k);
            *self.pool.get_unchecked_mut(self.used) = (value, *head);
            *head = self.used as u32;
        }
        self.used += 1;
        if k > self.highest {
            self.highest = k;
        }
    }

    #[cold]
    #[inline(never)]
    fn grow(&mut self, k: usize) {
        self.heads.resize((k + 1).next_power_of_two(), NONE);
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<(u32, u32)> {
        while self.current <= self.highest {
            // SAFETY: current ≤ highest < heads.len(); entry indices stored in heads and in
            // the pool's next links are < used ≤ pool.len().
            unsafe {
                let head = self.heads.get_unchecked_mut(self.current);
                if *head != NONE {
                    let (value, next) = *self.pool.get_unchecked(*head as usize);
                    *head = next;
                    return Some((self.current as u32, value));
                }
            }
            self.current += 1;
        }
        None
    }

    fn clear(&mut self) {
        let end = (self.highest + 1).min(self.heads.len());
        self.heads[..end].fill(NONE);
        self.used = 0;
        self.current = 0;
        self.highest = 0;
    }
}

/// Static per-action data, packed for one cache access per triggered action.
#[derive(Clone, Copy, Debug)]
struct OpRecord {
    add_lo: u32,
    add_hi: u32,
    cost: u32,
}

/// Per-evaluation per-action data: unsatisfied-precondition counter and accumulated cost.
#[derive(Clone, Copy, Debug)]
struct OpState {
    unsatisfied: u32,
    cost: u32,
}

/// Per-evaluation per-fact data.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FactState {
    pub(crate) cost: u32,
    pub(crate) supporter: u32,
}

/// The reusable exploration state.
pub struct RelaxedExploration<'t> {
    pub(crate) task: &'t SearchTask<'t>,
    combine: Combine,
    parts: ExplorationParts,
}

/// Everything a [`RelaxedExploration`] owns, without the task it explores: what
/// [`RelaxedExploration::into_parts`] hands back so that the exploration of the next
/// (restricted) task is built in the same memory.
#[derive(Default)]
pub struct ExplorationParts {
    ops: Vec<OpRecord>,
    adds: Vec<u32>,
    /// fact → actions having it as a precondition.
    precondition_of: Rows,
    op_template: Vec<OpState>,
    no_precondition: Vec<u32>,
    is_goal: Vec<bool>,
    goal_facts: Vec<u32>,
    facts: Vec<FactState>,
    op_state: Vec<OpState>,
    queue: BucketQueue,
}

const UNREACHED: FactState = FactState {
    cost: INF,
    supporter: INF,
};

impl<'t> RelaxedExploration<'t> {
    pub fn new(task: &'t SearchTask<'t>, combine: Combine) -> Self {
        RelaxedExploration::new_in(task, combine, ExplorationParts::default())
    }

    /// As [`new`](Self::new), in the memory of an earlier exploration.
    pub fn new_in(task: &'t SearchTask<'t>, combine: Combine, mut parts: ExplorationParts) -> Self {
        parts.rebuild(task);
        RelaxedExploration {
            task,
            combine,
            parts,
        }
    }

    /// The memory, for [`new_in`](Self::new_in).
    pub fn into_parts(self) -> ExplorationParts {
        self.parts
    }
    /// Computes fact costs from `state`. Returns `false` if some goal fact is unreachable.
    pub fn explore(&mut self, state: &PackedState) -> bool {
        match self.combine {
            Combine::Sum => self.explore_with::<false>(state),
            Combine::Max => self.explore_with::<true>(state),
        }
    }

    #[inline(always)]
    fn explore_with<const MAX: bool>(&mut self, state: &PackedState) -> bool {
        let ExplorationParts {
            ops,
            adds,
            precondition_of,
            op_template,
            no_precondition,
            is_goal,
            goal_facts,
            facts,
            op_state,
            queue,
        } = &mut self.parts;
        facts.fill(UNREACHED);
        op_state.copy_from_slice(op_template);
        queue.clear();
        let n_facts = facts.len();
        for (w, &word) in state.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let f = w * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                if f < n_facts {
                    facts[f].cost = 0;
                    queue.push(0, f as u32);
                }
            }
        }
        // SAFETY (for every unchecked access below): fact indices come from the task's lists
        // and are < |F| = facts.len(); action indices come from `precondition_of` and
        // `no_precondition`, built from the same task, and are < |A| = ops.len() =
        // op_state.len(); add ranges were built from `adds` itself. `new` checks these.
        macro_rules! reach {
            ($a:expr) => {{
                let a = $a;
                let op = unsafe { *ops.get_unchecked(a) };
                let cost = unsafe { op_state.get_unchecked(a) }
                    .cost
                    .saturating_add(op.cost);
                let effects = unsafe { adds.get_unchecked(op.add_lo as usize..op.add_hi as usize) };
                for &q in effects {
                    let fq = unsafe { facts.get_unchecked_mut(q as usize) };
                    if cost < fq.cost {
                        fq.cost = cost;
                        fq.supporter = a as u32;
                        queue.push(cost, q);
                    }
                }
            }};
        }
        for &a in no_precondition.iter() {
            reach!(a as usize);
        }
        let mut goals_left = goal_facts.len();
        if goals_left == 0 {
            return true;
        }
        while let Some((c, f)) = queue.pop() {
            let f = f as usize;
            if c > unsafe { facts.get_unchecked(f) }.cost {
                continue;
            }
            if unsafe { *is_goal.get_unchecked(f) } {
                goals_left -= 1;
                if goals_left == 0 {
                    return true;
                }
            }
            for &a in unsafe { precondition_of.row_unchecked(f) } {
                let a = a as usize;
                let st = unsafe { op_state.get_unchecked_mut(a) };
                st.cost = if MAX {
                    st.cost.max(c)
                } else {
                    st.cost.saturating_add(c)
                };
                st.unsatisfied -= 1;
                if st.unsatisfied == 0 {
                    reach!(a);
                }
            }
        }
        false
    }

    /// Sum (hadd) or max (hmax) of the goal facts' costs after [`explore`](Self::explore).
    pub fn goal_cost(&self) -> u32 {
        let costs = self
            .parts
            .goal_facts
            .iter()
            .map(|&g| self.parts.facts[g as usize].cost);
        match self.combine {
            Combine::Sum => costs.fold(0u32, |a, c| a.saturating_add(c)),
            Combine::Max => costs.max().unwrap_or(0),
        }
    }

    pub fn goal_facts(&self) -> &[u32] {
        &self.parts.goal_facts
    }

    /// The relaxed cost of fact `f` after [`explore`](Self::explore) (`u32::MAX`: unreached).
    #[inline]
    pub fn cost(&self, f: u32) -> u32 {
        self.parts.facts[f as usize].cost
    }

    /// The best supporter of fact `f` (`u32::MAX` for facts true in the state).
    #[inline]
    pub fn supporter(&self, f: u32) -> u32 {
        self.parts.facts[f as usize].supporter
    }
}

impl ExplorationParts {
    fn rebuild(&mut self, task: &SearchTask) {
        let n_facts = task.num_facts();
        let n_actions = task.num_actions();
        let ExplorationParts {
            ops,
            adds,
            precondition_of,
            op_template,
            no_precondition,
            is_goal,
            goal_facts,
            facts,
            op_state,
            queue,
        } = self;
        no_precondition.clear();
        ops.clear();
        adds.clear();
        for a in 0..n_actions {
            if task.pre(a).is_empty() {
                no_precondition.push(a as u32);
            }
            let add_lo = adds.len() as u32;
            adds.extend_from_slice(task.add(a));
            ops.push(OpRecord {
                add_lo,
                add_hi: adds.len() as u32,
                cost: task.cost(a),
            });
        }
        goal_facts.clear();
        goal_facts.extend_from_slice(&task.ground().goal);
        is_goal.clear();
        is_goal.resize(n_facts, false);
        for &g in goal_facts.iter() {
            is_goal[g as usize] = true;
        }
        assert!(
            adds.iter().all(|&f| (f as usize) < n_facts),
            "action effects must name facts of the task"
        );
        op_template.clear();
        op_template.extend((0..n_actions).map(|a| OpState {
            unsatisfied: task.pre(a).len() as u32,
            cost: 0,
        }));
        precondition_of.transpose_into(n_facts, n_actions, |a| task.pre(a));
        op_state.clear();
        op_state.extend_from_slice(op_template);
        facts.clear();
        facts.resize(n_facts, UNREACHED);
        queue.reserve_exactly(n_facts + adds.len());
    }
}

/// hadd or hmax as a [`Heuristic`].
pub struct RelaxationHeuristic<'t> {
    exploration: RelaxedExploration<'t>,
}

impl<'t> RelaxationHeuristic<'t> {
    pub fn new(task: &'t SearchTask<'t>, combine: Combine) -> Self {
        RelaxationHeuristic {
            exploration: RelaxedExploration::new(task, combine),
        }
    }
}

impl Heuristic for RelaxationHeuristic<'_> {
    fn evaluate(&mut self, state: &PackedState) -> Option<u32> {
        if self.exploration.explore(state) {
            Some(self.exploration.goal_cost())
        } else {
            None
        }
    }

    fn is_admissible(&self) -> bool {
        self.exploration.combine == Combine::Max
    }
}
