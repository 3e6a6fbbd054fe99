//! State evaluators over the delete relaxation, one file each.
//!
//! All work on a [`SearchTask`] view, so a heuristic built for a restricted action subset
//! reasons only with that subset: inside a PLAHX subspace, hFF = ∞ means the goal is out of
//! reach *with these actions*, and the state is pruned.

mod blind;
mod ff;
mod goal_count;
mod lmcut;
mod relaxation;

pub use blind::Blind;
pub use ff::{FfHeuristic, FfParts};
pub use goal_count::GoalCount;
pub use lmcut::LmCut;
pub use relaxation::{Combine, ExplorationParts, RelaxationHeuristic, RelaxedExploration};

use crate::search::{registry::PackedState, SearchTask};
use serde::{Deserialize, Serialize};

/// A state evaluator.
pub trait Heuristic {
    /// The estimate for `state`, or `None` if the goal is unreachable from it (a dead end).
    fn evaluate(&mut self, state: &PackedState) -> Option<u32>;

    /// Preferred (helpful) actions of the state last evaluated, as local action indices.
    fn preferred(&self, out: &mut Vec<u32>) {
        out.clear();
    }

    /// Whether `evaluate` never overestimates the optimal cost.
    fn is_admissible(&self) -> bool;
}

/// The heuristics the command line can name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum HeuristicKind {
    /// hFF: cost of a relaxed plan extracted from hadd's best supporters.
    #[default]
    Ff,
    /// hadd: sum of relaxed fact costs.
    Add,
    /// hmax: max of relaxed fact costs (admissible).
    Max,
    /// LM-cut: disjunctive action landmarks (admissible, much tighter than hmax).
    Lmcut,
    /// Number of unsatisfied goal facts.
    GoalCount,
    /// 0 for every state (admissible; uninformed search).
    Blind,
}

impl HeuristicKind {
    pub const ALL: [HeuristicKind; 6] = [
        HeuristicKind::Ff,
        HeuristicKind::Add,
        HeuristicKind::Max,
        HeuristicKind::Lmcut,
        HeuristicKind::GoalCount,
        HeuristicKind::Blind,
    ];

    pub fn name(self) -> &'static str {
        match self {
            HeuristicKind::Ff => "ff",
            HeuristicKind::Add => "add",
            HeuristicKind::Max => "max",
            HeuristicKind::Lmcut => "lmcut",
            HeuristicKind::GoalCount => "goalcount",
            HeuristicKind::Blind => "blind",
        }
    }

    /// Builds the evaluator for a task view.
    ///
    /// ```
    /// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground, search::SearchTask};
    /// use plahx_core::heuristic::{Heuristic, HeuristicKind};
    /// # let d = SourceFile::new("d", "(define (domain d) (:predicates (p) (q) (r)) (:action a :parameters () :precondition (p) :effect (q)) (:action b :parameters () :precondition (q) :effect (r)))");
    /// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:init (p)) (:goal (r)))");
    /// let g = ground(&parse_task(&d, &p).unwrap().0);
    /// let view = SearchTask::new(&g);
    /// let mut h = HeuristicKind::Ff.build(&view);
    /// assert_eq!(h.evaluate(&view.initial_state()), Some(2));
    /// ```
    pub fn build<'t>(self, task: &'t SearchTask<'t>) -> Box<dyn Heuristic + 't> {
        match self {
            HeuristicKind::Ff => Box::new(FfHeuristic::new(task)),
            HeuristicKind::Add => Box::new(RelaxationHeuristic::new(task, Combine::Sum)),
            HeuristicKind::Max => Box::new(RelaxationHeuristic::new(task, Combine::Max)),
            HeuristicKind::Lmcut => Box::new(LmCut::new(task)),
            HeuristicKind::GoalCount => Box::new(GoalCount::new(task)),
            HeuristicKind::Blind => Box::new(Blind::new(task)),
        }
    }
}

impl std::str::FromStr for HeuristicKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        HeuristicKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown heuristic `{s}` (expected ff, add, max, lmcut, goalcount or blind)"
                )
            })
    }
}

impl std::fmt::Display for HeuristicKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests;
