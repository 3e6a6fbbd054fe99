//! hFF (Hoffmann & Nebel 2001): the cost of a relaxed plan.
//!
//! After an hadd exploration ([`RelaxedExploration`]), the relaxed plan is collected backwards
//! from the goal facts through each fact's best supporter. Marks are epoch-stamped, so clearing
//! them between evaluations is free. Relaxed-plan actions whose preconditions all hold in the
//! evaluated state are its *preferred* (helpful) actions, which GBFS expands first.

use super::relaxation::{Combine, ExplorationParts, RelaxedExploration, INF};
use super::Heuristic;
use crate::search::{registry::PackedState, SearchTask};

pub struct FfHeuristic<'t> {
    exploration: RelaxedExploration<'t>,
    action_epoch: Vec<u32>,
    fact_epoch: Vec<u32>,
    epoch: u32,
    stack: Vec<u32>,
    preferred: Vec<u32>,
}

/// What an [`FfHeuristic`] owns, without its task: the next heuristic is built in it.
#[derive(Default)]
pub struct FfParts {
    exploration: ExplorationParts,
    action_epoch: Vec<u32>,
    fact_epoch: Vec<u32>,
    stack: Vec<u32>,
    preferred: Vec<u32>,
}

impl<'t> FfHeuristic<'t> {
    pub fn new(task: &'t SearchTask<'t>) -> Self {
        FfHeuristic::new_in(task, FfParts::default())
    }

    /// As [`new`](Self::new), in the memory of an earlier heuristic
    /// ([`into_parts`](Self::into_parts)).
    pub fn new_in(task: &'t SearchTask<'t>, parts: FfParts) -> Self {
        let FfParts {
            exploration,
            mut action_epoch,
            mut fact_epoch,
            mut stack,
            mut preferred,
        } = parts;
        action_epoch.clear();
        action_epoch.resize(task.num_actions(), 0);
        fact_epoch.clear();
        fact_epoch.resize(task.num_facts(), 0);
        stack.clear();
        preferred.clear();
        FfHeuristic {
            exploration: RelaxedExploration::new_in(task, Combine::Sum, exploration),
            action_epoch,
            fact_epoch,
            epoch: 0,
            stack,
            preferred,
        }
    }

    /// The heuristic's memory, for [`new_in`](Self::new_in).
    pub fn into_parts(self) -> FfParts {
        FfParts {
            exploration: self.exploration.into_parts(),
            action_epoch: self.action_epoch,
            fact_epoch: self.fact_epoch,
            stack: self.stack,
            preferred: self.preferred,
        }
    }

    fn next_epoch(&mut self) {
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.action_epoch.fill(0);
            self.fact_epoch.fill(0);
            self.epoch = 1;
        }
    }
}

impl Heuristic for FfHeuristic<'_> {
    fn evaluate(&mut self, state: &PackedState) -> Option<u32> {
        self.preferred.clear();
        if !self.exploration.explore(state) {
            return None;
        }
        self.next_epoch();
        let epoch = self.epoch;
        let task = self.exploration.task;
        let mut h: u32 = 0;
        self.stack.clear();
        for &g in self.exploration.goal_facts() {
            if self.fact_epoch[g as usize] != epoch {
                self.fact_epoch[g as usize] = epoch;
                self.stack.push(g);
            }
        }
        while let Some(f) = self.stack.pop() {
            if self.exploration.cost(f) == 0 {
                continue;
            }
            let a = self.exploration.supporter(f);
            debug_assert_ne!(a, INF);
            if self.action_epoch[a as usize] == epoch {
                continue;
            }
            self.action_epoch[a as usize] = epoch;
            h = h.saturating_add(task.cost(a as usize));
            let mut applicable = true;
            for &p in task.pre(a as usize) {
                if self.exploration.cost(p) != 0 {
                    applicable = false;
                }
                if self.fact_epoch[p as usize] != epoch {
                    self.fact_epoch[p as usize] = epoch;
                    self.stack.push(p);
                }
            }
            if applicable {
                self.preferred.push(a);
            }
        }
        Some(h)
    }

    fn preferred(&self, out: &mut Vec<u32>) {
        out.clear();
        out.extend_from_slice(&self.preferred);
    }

    fn is_admissible(&self) -> bool {
        false
    }
}
