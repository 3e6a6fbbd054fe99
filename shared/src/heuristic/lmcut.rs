//! LM-cut (Helmert & Domshlak 2009): an admissible heuristic from disjunctive action
//! landmarks found by repeated cuts in the hmax justification graph.
//!
//! Each round computes hmax under the current (reduced) action costs, recording for every
//! action its precondition choice function pcf(a) — the precondition with the highest hmax,
//! i.e. the last one Dijkstra reaches. The justification graph has an edge pcf(a) → q for each
//! add effect q of a, weighted c(a). The goal zone V* is every fact that reaches the goal
//! through zero-cost edges; the cut is every action leading from the part reachable from the
//! state without entering V* into V*. Its cheapest cost m is a landmark cost: h += m, and m is
//! taken off every cut action. Rounds repeat until the goal has hmax 0.
//!
//! Two artificial facts make every action have a precondition (`TRUE`, holding in every
//! state) and the goal a single fact (`GOAL`, added by a zero-cost action needing all goal
//! facts). Negative preconditions are ignored, as in every delete relaxation.

use super::Heuristic;
use crate::search::{registry::PackedState, task::Rows, SearchTask};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

const INF: u32 = u32::MAX;

pub struct LmCut<'t> {
    n_facts: usize,
    true_fact: u32,
    goal_fact: u32,
    /// Operators: the task's actions, then the goal action.
    pre: Rows,
    add: Rows,
    base_cost: Vec<u32>,
    precondition_of: Rows,
    achievers: Rows,
    // Per-evaluation buffers.
    cost: Vec<u32>,
    fact_h: Vec<u32>,
    op_h: Vec<u32>,
    pcf: Vec<u32>,
    unsatisfied: Vec<u32>,
    in_goal_zone: Vec<bool>,
    reached: Vec<bool>,
    heap: BinaryHeap<Reverse<(u32, u32)>>,
    stack: Vec<u32>,
    _task: std::marker::PhantomData<&'t ()>,
}

impl<'t> LmCut<'t> {
    pub fn new(task: &'t SearchTask<'t>) -> Self {
        let n = task.num_facts();
        let true_fact = n as u32;
        let goal_fact = n as u32 + 1;
        let n_ops = task.num_actions() + 1;
        let goal = &task.ground().goal;
        let (true_row, goal_row) = ([true_fact], [goal_fact]);
        // Every operator has a precondition (TRUE when the action has none); the last
        // operator is the goal action.
        let pre_row = |op: usize| -> &[u32] {
            let row = if op < task.num_actions() {
                task.pre(op)
            } else {
                goal
            };
            if row.is_empty() {
                &true_row
            } else {
                row
            }
        };
        let add_row = |op: usize| -> &[u32] {
            if op < task.num_actions() {
                task.add(op)
            } else {
                &goal_row
            }
        };
        let pre = Rows::from_fn(n_ops, pre_row);
        let add = Rows::from_fn(n_ops, add_row);
        let mut base_cost: Vec<u32> = (0..task.num_actions()).map(|a| task.cost(a)).collect();
        base_cost.push(0);
        let precondition_of = Rows::transposed(n + 2, n_ops, |op| pre.row(op));
        let achievers = Rows::transposed(n + 2, n_ops, |op| add.row(op));
        LmCut {
            n_facts: n + 2,
            true_fact,
            goal_fact,
            pre,
            add,
            precondition_of,
            achievers,
            cost: base_cost.clone(),
            base_cost,
            fact_h: vec![INF; n + 2],
            op_h: vec![INF; n_ops],
            pcf: vec![INF; n_ops],
            unsatisfied: vec![0; n_ops],
            in_goal_zone: vec![false; n + 2],
            reached: vec![false; n + 2],
            heap: BinaryHeap::new(),
            stack: Vec::new(),
            _task: std::marker::PhantomData,
        }
    }

    /// hmax under the current costs, with pcf; returns hmax of the goal fact.
    fn hmax(&mut self, state: &PackedState) -> u32 {
        self.fact_h.fill(INF);
        self.op_h.fill(INF);
        for op in 0..self.unsatisfied.len() {
            self.unsatisfied[op] = self.pre.row(op).len() as u32;
        }
        self.heap.clear();
        let start = |f: u32, fact_h: &mut Vec<u32>, heap: &mut BinaryHeap<Reverse<(u32, u32)>>| {
            if fact_h[f as usize] != 0 {
                fact_h[f as usize] = 0;
                heap.push(Reverse((0, f)));
            }
        };
        for (w, &word) in state.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let f = (w * 64) as u32 + bits.trailing_zeros();
                bits &= bits - 1;
                if (f as usize) < self.n_facts - 2 {
                    start(f, &mut self.fact_h, &mut self.heap);
                }
            }
        }
        start(self.true_fact, &mut self.fact_h, &mut self.heap);
        while let Some(Reverse((c, f))) = self.heap.pop() {
            if c > self.fact_h[f as usize] {
                continue;
            }
            for &op in self.precondition_of.row(f as usize) {
                let op = op as usize;
                self.unsatisfied[op] -= 1;
                if self.unsatisfied[op] == 0 {
                    // Dijkstra order: f is the precondition with the highest hmax.
                    self.pcf[op] = f;
                    let h = c.saturating_add(self.cost[op]);
                    self.op_h[op] = h;
                    for &q in self.add.row(op) {
                        if h < self.fact_h[q as usize] {
                            self.fact_h[q as usize] = h;
                            self.heap.push(Reverse((h, q)));
                        }
                    }
                }
            }
        }
        self.fact_h[self.goal_fact as usize]
    }
}

impl LmCut<'_> {
    /// The disjunctive action landmarks LM-cut finds for `state`, one cut per round, each as
    /// ascending local action indices (the goal action excluded): every plan from `state`
    /// contains at least one action of each cut. `None` for a dead end.
    ///
    /// ```
    /// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground, search::SearchTask};
    /// use plahx_core::heuristic::LmCut;
    /// # let d = SourceFile::new("d", "(define (domain d) (:predicates (p) (q) (r)) (:action a :parameters () :precondition (p) :effect (q)) (:action b :parameters () :precondition (q) :effect (r)))");
    /// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:init (p)) (:goal (r)))");
    /// let g = ground(&parse_task(&d, &p).unwrap().0);
    /// let view = SearchTask::new(&g);
    /// let (h, cuts) = LmCut::new(&view).landmarks(&view.initial_state()).unwrap();
    /// assert_eq!((h, cuts.len()), (2, 2)); // {b}, then {a}
    /// ```
    pub fn landmarks(&mut self, state: &PackedState) -> Option<(u32, Vec<Vec<u32>>)> {
        let goal_op = self.base_cost.len() - 1;
        let mut cuts = Vec::new();
        let h = self.cut_rounds(state, |cut| {
            cuts.push(
                cut.iter()
                    .filter(|&&op| op != goal_op)
                    .map(|&op| op as u32)
                    .collect(),
            )
        })?;
        Some((h, cuts))
    }

    /// Runs LM-cut's rounds on `state`, handing each cut to `on_cut`; the heuristic value, or
    /// `None` for a dead end.
    fn cut_rounds(&mut self, state: &PackedState, mut on_cut: impl FnMut(&[usize])) -> Option<u32> {
        self.cost.copy_from_slice(&self.base_cost);
        let mut h: u32 = 0;
        loop {
            let g = self.hmax(state);
            if g == INF {
                return None;
            }
            if g == 0 {
                return Some(h);
            }
            // Goal zone: facts reaching GOAL through zero-cost justification edges.
            self.in_goal_zone.fill(false);
            self.in_goal_zone[self.goal_fact as usize] = true;
            self.stack.clear();
            self.stack.push(self.goal_fact);
            while let Some(q) = self.stack.pop() {
                for &op in self.achievers.row(q as usize) {
                    let op = op as usize;
                    if self.op_h[op] == INF || self.cost[op] != 0 {
                        continue;
                    }
                    let p = self.pcf[op];
                    if !self.in_goal_zone[p as usize] {
                        self.in_goal_zone[p as usize] = true;
                        self.stack.push(p);
                    }
                }
            }
            // Forward from the zero-hmax facts without entering the goal zone; the actions
            // crossing into it form the cut.
            self.reached.fill(false);
            self.stack.clear();
            for f in 0..self.n_facts as u32 {
                if self.fact_h[f as usize] == 0 && !self.in_goal_zone[f as usize] {
                    self.reached[f as usize] = true;
                    self.stack.push(f);
                }
            }
            let mut cut: Vec<usize> = Vec::new();
            while let Some(p) = self.stack.pop() {
                for &op in self.precondition_of.row(p as usize) {
                    let op = op as usize;
                    if self.op_h[op] == INF || self.pcf[op] != p {
                        continue;
                    }
                    let mut crosses = false;
                    for &q in self.add.row(op) {
                        if self.in_goal_zone[q as usize] {
                            crosses = true;
                        } else if !self.reached[q as usize] {
                            self.reached[q as usize] = true;
                            self.stack.push(q);
                        }
                    }
                    if crosses {
                        cut.push(op);
                    }
                }
            }
            cut.sort_unstable();
            cut.dedup();
            let m = cut.iter().map(|&op| self.cost[op]).min().unwrap_or(0);
            if m == 0 {
                // Cannot happen for a correct cut (zero-cost crossings put their pcf in the
                // zone); stop rather than loop forever.
                debug_assert!(false, "LM-cut found a zero-cost cut");
                return Some(h);
            }
            h = h.saturating_add(m);
            on_cut(&cut);
            for op in cut {
                self.cost[op] -= m;
            }
        }
    }
}

impl Heuristic for LmCut<'_> {
    fn evaluate(&mut self, state: &PackedState) -> Option<u32> {
        self.cut_rounds(state, |_| {})
    }

    fn is_admissible(&self) -> bool {
        true
    }
}
