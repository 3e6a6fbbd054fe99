//! What the run knows about the task before the population starts, from the delete
//! relaxation of the whole action set at s_I: the relaxed plan hFF extracts, and LM-cut's
//! disjunctive action landmarks. Seeding (`seeding.rs`) turns them into genomes, the effort
//! budgets (`effort.rs`) scale with them, and [`relaxed_plan`] is also what a failed local
//! search's member grows by (`growth.rs`).
//!
//! Everything here is a pure function of the ground task, so every process of a cluster that
//! builds an [`super::IslandContext`] computes the same guidance.

use crate::ground::GroundTask;
use crate::heuristic::{Combine, LmCut, RelaxedExploration};
use crate::search::{registry::PackedState, SearchTask};

/// The relaxed plan and the landmarks of s_I over all actions (global indices).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Guidance {
    /// The actions of hFF's relaxed plan from s_I (hadd best supporters), ascending.
    pub relaxed_plan: Vec<u32>,
    /// LM-cut's cuts at s_I, in the order LM-cut found them; each ascending. Every plan holds
    /// at least one action of each.
    pub landmarks: Vec<Vec<u32>>,
    /// hFF(s_I); `None` when the relaxation proves the task unsolvable.
    pub h_ff: Option<u32>,
    /// LM-cut(s_I), an admissible lower bound on every plan's cost.
    pub lmcut: Option<u32>,
}

impl Guidance {
    /// The guidance of `task` (nothing for a task the grounder proved unsolvable).
    ///
    /// ```
    /// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
    /// use plahx_core::plahx::Guidance;
    /// # let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) :effect (and (at ?y) (not (at ?x)))))");
    /// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c) (:init (at a) (link a b) (link b c) (link b a)) (:goal (at c)))");
    /// let g = ground(&parse_task(&d, &p).unwrap().0);
    /// let guide = Guidance::new(&g);
    /// assert_eq!((guide.h_ff, guide.lmcut), (Some(2), Some(2)));
    /// let names: Vec<&str> = guide.relaxed_plan.iter().map(|&a| g.actions[a as usize].name.as_str()).collect();
    /// assert_eq!(names, ["(go a b)", "(go b c)"]);
    /// assert_eq!(guide.landmarks.len(), 2);
    /// ```
    pub fn new(task: &GroundTask) -> Guidance {
        if task.unsolvable.is_some() {
            return Guidance::default();
        }
        let view = SearchTask::new(task);
        let init = view.initial_state();
        let mut exploration = RelaxedExploration::new(&view, Combine::Sum);
        let relaxed_plan = relaxed_plan(&mut exploration, &init);
        let h_ff = relaxed_plan.as_ref().map(|p| {
            p.iter()
                .map(|&a| view.cost(a as usize))
                .fold(0u32, u32::saturating_add)
        });
        let mut lmcut = LmCut::new(&view);
        let (lmcut_value, landmarks) = match lmcut.landmarks(&init) {
            Some((h, cuts)) => (Some(h), cuts),
            None => (None, Vec::new()),
        };
        Guidance {
            relaxed_plan: relaxed_plan.unwrap_or_default(),
            landmarks,
            h_ff,
            lmcut: lmcut_value,
        }
    }
}

/// The actions of the relaxed plan hFF extracts from `state` (hadd best supporters, collected
/// backwards from the goal), as ascending action indices of the exploration's view; `None`
/// when some goal fact is unreachable even relaxed.
///
/// ```
/// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground, search::SearchTask};
/// use plahx_core::heuristic::{Combine, RelaxedExploration};
/// use plahx_core::plahx::relaxed_plan;
/// # let d = SourceFile::new("d", "(define (domain d) (:predicates (p) (q) (r)) (:action a :parameters () :precondition (p) :effect (q)) (:action b :parameters () :precondition (q) :effect (r)))");
/// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:init (p)) (:goal (r)))");
/// let g = ground(&parse_task(&d, &p).unwrap().0);
/// let view = SearchTask::new(&g);
/// let mut x = RelaxedExploration::new(&view, Combine::Sum);
/// assert_eq!(relaxed_plan(&mut x, &view.initial_state()), Some(vec![0, 1]));
/// ```
pub fn relaxed_plan(exploration: &mut RelaxedExploration, state: &PackedState) -> Option<Vec<u32>> {
    let mut plan = Vec::new();
    relaxed_plan_into(
        exploration,
        state,
        &mut RelaxedPlanMarks::default(),
        &mut plan,
    )
    .then(|| {
        plan.sort_unstable();
        plan
    })
}

/// Appends the actions of [`relaxed_plan`] from `state` to `plan`, unsorted, using `marks`
/// for the facts and actions already collected; `false` (nothing appended) when some goal
/// fact is unreachable. The form for loops that collect many relaxed plans.
pub fn relaxed_plan_into(
    exploration: &mut RelaxedExploration,
    state: &PackedState,
    marks: &mut RelaxedPlanMarks,
    plan: &mut Vec<u32>,
) -> bool {
    if !exploration.explore(state) {
        return false;
    }
    let view = exploration.task;
    marks.start(view.num_facts(), view.num_actions());
    let RelaxedPlanMarks {
        fact,
        action,
        epoch,
        stack,
    } = marks;
    let epoch = *epoch;
    stack.clear();
    for &g in exploration.goal_facts() {
        if std::mem::replace(&mut fact[g as usize], epoch) != epoch {
            stack.push(g);
        }
    }
    while let Some(f) = stack.pop() {
        if exploration.cost(f) == 0 {
            continue;
        }
        let a = exploration.supporter(f);
        if std::mem::replace(&mut action[a as usize], epoch) == epoch {
            continue;
        }
        plan.push(a);
        for &p in view.pre(a as usize) {
            if std::mem::replace(&mut fact[p as usize], epoch) != epoch {
                stack.push(p);
            }
        }
    }
    true
}

/// The marks [`relaxed_plan_into`] keeps between calls: epoch stamps per fact and action, so
/// that starting a new relaxed plan clears nothing.
#[derive(Default)]
pub struct RelaxedPlanMarks {
    fact: Vec<u32>,
    action: Vec<u32>,
    epoch: u32,
    stack: Vec<u32>,
}

impl RelaxedPlanMarks {
    fn start(&mut self, facts: usize, actions: usize) {
        self.fact.resize(facts, 0);
        self.action.resize(actions, 0);
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.fact.fill(0);
            self.action.fill(0);
            self.epoch = 1;
        }
    }
}
