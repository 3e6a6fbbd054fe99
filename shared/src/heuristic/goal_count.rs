//! The goal-count heuristic: how many goal literals the state violates.

use super::Heuristic;
use crate::search::{registry::holds, registry::PackedState, SearchTask};

pub struct GoalCount<'t> {
    task: &'t SearchTask<'t>,
}

impl<'t> GoalCount<'t> {
    pub fn new(task: &'t SearchTask<'t>) -> Self {
        GoalCount { task }
    }
}

impl Heuristic for GoalCount<'_> {
    fn evaluate(&mut self, state: &PackedState) -> Option<u32> {
        let g = self.task.ground();
        let missing = g.goal.iter().filter(|&&f| !holds(state, f)).count()
            + g.goal_neg.iter().filter(|&&f| holds(state, f)).count();
        Some(missing as u32)
    }

    fn is_admissible(&self) -> bool {
        false
    }
}
