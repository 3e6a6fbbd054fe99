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
#[derive(Default)]
struct BucketQueue {
    buckets: Vec<Vec<u32>>,
    current: usize,
    highest: usize,
    len: usize,
}

impl BucketQueue {
    #[inline]
    fn push(&mut self, key: u32, value: u32) {
        let k = key as usize;
        if k >= self.buckets.len() {
            self.buckets.resize_with(k + 1, Vec::new);
        }
        debug_assert!(k >= self.current);
        self.buckets[k].push(value);
        self.highest = self.highest.max(k);
        self.len += 1;
    }

    #[inline]
    fn pop(&mut self) -> Option<(u32, u32)> {
        if self.len == 0 {
            return None;
        }
        while self.buckets[self.current].is_empty() {
            self.current += 1;
        }
        self.len -= 1;
        let v = self.buckets[self.current].pop().unwrap();
        Some((self.current as u32, v))
    }

    fn clear(&mut self) {
        let end = (self.highest + 1).min(self.buckets.len());
        for b in &mut self.buckets[..end] {
            b.clear();
        }
        self.current = 0;
        self.highest = 0;
        self.len = 0;
    }
}

/// The reusable exploration state.
pub struct RelaxedExploration<'t> {
    pub(crate) task: &'t SearchTask<'t>,
    combine: Combine,
    /// fact → actions having it as a precondition.
    precondition_of: Rows,
    pre_count: Vec<u32>,
    no_precondition: Vec<u32>,
    is_goal: Vec<bool>,
    goal_facts: Vec<u32>,
    pub(crate) fact_cost: Vec<u32>,
    pub(crate) supporter: Vec<u32>,
    unsatisfied: Vec<u32>,
    action_cost: Vec<u32>,
    queue: BucketQueue,
}

impl<'t> RelaxedExploration<'t> {
    pub fn new(task: &'t SearchTask<'t>, combine: Combine) -> Self {
        let n_facts = task.num_facts();
        let n_actions = task.num_actions();
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); n_facts];
        let mut no_precondition = Vec::new();
        for a in 0..n_actions {
            if task.pre(a).is_empty() {
                no_precondition.push(a as u32);
            }
            for &f in task.pre(a) {
                lists[f as usize].push(a as u32);
            }
        }
        let goal_facts = task.ground().goal.clone();
        let mut is_goal = vec![false; n_facts];
        for &g in &goal_facts {
            is_goal[g as usize] = true;
        }
        RelaxedExploration {
            task,
            combine,
            precondition_of: Rows::from_iter(lists.iter().map(Vec::as_slice)),
            pre_count: (0..n_actions).map(|a| task.pre(a).len() as u32).collect(),
            no_precondition,
            is_goal,
            goal_facts,
            fact_cost: vec![INF; n_facts],
            supporter: vec![INF; n_facts],
            unsatisfied: vec![0; n_actions],
            action_cost: vec![0; n_actions],
            queue: BucketQueue::default(),
        }
    }

    /// Computes fact costs from `state`. Returns `false` if some goal fact is unreachable.
    pub fn explore(&mut self, state: &PackedState) -> bool {
        let RelaxedExploration {
            task,
            combine,
            precondition_of,
            pre_count,
            no_precondition,
            is_goal,
            goal_facts,
            fact_cost,
            supporter,
            unsatisfied,
            action_cost,
            queue,
        } = self;
        let task: &SearchTask = task;
        fact_cost.fill(INF);
        unsatisfied.copy_from_slice(pre_count);
        action_cost.fill(0);
        queue.clear();
        for (w, &word) in state.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let f = w * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                if f < fact_cost.len() {
                    fact_cost[f] = 0;
                    supporter[f] = INF;
                    queue.push(0, f as u32);
                }
            }
        }
        let mut reach =
            |a: usize, action_cost: &[u32], fact_cost: &mut [u32], queue: &mut BucketQueue| {
                let cost = action_cost[a].saturating_add(task.cost(a));
                for &q in task.add(a) {
                    if cost < fact_cost[q as usize] {
                        fact_cost[q as usize] = cost;
                        supporter[q as usize] = a as u32;
                        queue.push(cost, q);
                    }
                }
            };
        for &a in no_precondition.iter() {
            reach(a as usize, action_cost, fact_cost, queue);
        }
        let mut goals_left = goal_facts.len();
        if goals_left == 0 {
            return true;
        }
        while let Some((c, f)) = queue.pop() {
            let f = f as usize;
            if c > fact_cost[f] {
                continue;
            }
            if is_goal[f] {
                goals_left -= 1;
                if goals_left == 0 {
                    return true;
                }
            }
            for &a in precondition_of.row(f) {
                let a = a as usize;
                action_cost[a] = match combine {
                    Combine::Sum => action_cost[a].saturating_add(c),
                    Combine::Max => action_cost[a].max(c),
                };
                unsatisfied[a] -= 1;
                if unsatisfied[a] == 0 {
                    reach(a, action_cost, fact_cost, queue);
                }
            }
        }
        false
    }

    /// Sum (hadd) or max (hmax) of the goal facts' costs after [`explore`](Self::explore).
    pub fn goal_cost(&self) -> u32 {
        let costs = self.goal_facts.iter().map(|&g| self.fact_cost[g as usize]);
        match self.combine {
            Combine::Sum => costs.fold(0u32, |a, c| a.saturating_add(c)),
            Combine::Max => costs.max().unwrap_or(0),
        }
    }

    pub fn goal_facts(&self) -> &[u32] {
        &self.goal_facts
    }

    /// Whether a fact holds in the explored state itself (cost 0).
    #[inline]
    pub fn is_true(&self, f: u32) -> bool {
        self.fact_cost[f as usize] == 0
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
