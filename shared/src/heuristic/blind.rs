//! The blind heuristic: 0 in goal states, else the cheapest action cost (admissible).

use super::Heuristic;
use crate::search::{registry::PackedState, SearchTask};

pub struct Blind<'t> {
    task: &'t SearchTask<'t>,
    min_cost: u32,
}

impl<'t> Blind<'t> {
    pub fn new(task: &'t SearchTask<'t>) -> Self {
        let min_cost = (0..task.num_actions())
            .map(|a| task.cost(a))
            .min()
            .unwrap_or(0);
        Blind { task, min_cost }
    }
}

impl Heuristic for Blind<'_> {
    fn evaluate(&mut self, state: &PackedState) -> Option<u32> {
        Some(if self.task.is_goal(state) {
            0
        } else {
            self.min_cost
        })
    }

    fn is_admissible(&self) -> bool {
        true
    }
}
