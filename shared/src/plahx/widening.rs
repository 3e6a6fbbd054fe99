//! Widening: an island that holds no plan and whose searches run out of subspace before they
//! run out of budget makes its subspaces larger and its searches longer.
//!
//! A search that *exhausts* its subspace (ends below its expansion budget without a plan) has
//! proven that the subspace holds no plan from s_I, and it was cheap. When most of a
//! generation's searches end that way, l_max and the budget, not the search, are what stop
//! the island. Hanoi is the case that needs this (DESIGN.md, "PLAHX at scale"): a subspace
//! holds a plan only when it holds nearly every action of the plan, so with l_max = ⌊|A|/2⌋
//! no genome ever does, and hFF(s_I) = 8 for a 255-step optimum sets a local budget far
//! below the 2 500 expansions even the full-space GBFS needs.
//!
//! Each of the [`WIDENING_STEPS`] steps moves the island's l_max an equal share of the way
//! to the whole pool of non-critical actions and doubles its local budget. An island widens
//! only while f_global is unbounded, one step after [`PATIENCE`] such generations in a row
//! (directed growth mends most subspaces that lack an action within a few generations, and
//! a wider island's searches cost more: with 3, blocks-15 and depot p04 widened too and took
//! 2–5× the CPU time; with 5, of the 21 scale instances only Hanoi's and blocks-13 do), and
//! never narrows again. Searches that end at their budget are the opposite signal (the subspace is large
//! enough to be expensive), so they do not widen. Only scaled effort widens: fixed budgets
//! (and the paper) keep l_max and the budget as configured. An l_max set as a number
//! (`max_subspace = 40`) stays a hard cap; only the default `"half"` grows.

use super::config::SubspaceLimit;
use super::effort::Budgets;
use super::genome::ActionSpace;
use super::local::LocalResult;
use std::borrow::Cow;

/// The number of steps from the configured l_max to the whole pool.
pub const WIDENING_STEPS: u32 = 2;

/// Generations in a row without a plan whose searches exhausted their subspaces, per step.
pub const PATIENCE: u32 = 5;

/// How far an island has widened.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    serde::Serialize,
    serde::Deserialize,
)]
pub struct Widening {
    /// 0 = as configured, [`WIDENING_STEPS`] = the whole pool.
    pub steps: u32,
    /// Generations in a row that asked for the next step.
    streak: u32,
}

impl Widening {
    /// The width after `steps` steps.
    pub fn at(steps: u32) -> Widening {
        Widening { steps, streak: 0 }
    }

    /// The budget of one local search under f_global = `bound` at this width: the configured
    /// one at width 0; wider, the local budget doubled per step for every search, improving
    /// ones included (the island has shown that its searches are too short for the task, so
    /// the improving searches' halving goes too).
    ///
    /// ```
    /// use plahx_core::plahx::{Budgets, Widening};
    /// let b = Budgets { local: 768, improve: 384, population: 200_000, polish: 768 };
    /// assert_eq!(Widening::at(0).budget(&b, u32::MAX), 768);
    /// assert_eq!(Widening::at(0).budget(&b, 300), 384);
    /// assert_eq!(Widening::at(1).budget(&b, 300), 1536);
    /// assert_eq!(Widening::at(2).budget(&b, u32::MAX), 3072);
    /// ```
    pub fn budget(self, budgets: &Budgets, bound: u32) -> u64 {
        if self.steps == 0 {
            budgets.local_under(bound)
        } else {
            self.scaled(budgets.local)
        }
    }

    /// `expansions` doubled per step of this width (the polishing search of a run whose
    /// widest island is this wide).
    ///
    /// ```
    /// use plahx_core::plahx::Widening;
    /// assert_eq!(Widening::at(0).scaled(768), 768);
    /// assert_eq!(Widening::at(2).scaled(768), 3072);
    /// ```
    pub fn scaled(self, expansions: u64) -> u64 {
        expansions.saturating_mul(1u64 << self.steps.min(WIDENING_STEPS))
    }

    /// The action space at this width: `space` with l_max moved `steps` of
    /// [`WIDENING_STEPS`] shares of the way to |pool| (`space` itself at width 0).
    ///
    /// ```
    /// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
    /// use plahx_core::plahx::{ActionSpace, Widening};
    /// # let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) :effect (and (at ?y) (not (at ?x)))))");
    /// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c d e f) (:init (at a) (link a b) (link b c) (link c d) (link d e) (link e f) (link b a) (link c b) (link d c) (link e d) (link f e) (link a c)) (:goal (at f)))");
    /// let g = ground(&parse_task(&d, &p).unwrap().0);
    /// let space = ActionSpace::new(&g, 3);
    /// let pool = space.pool.len(); // 8: every move but the three critical ones
    /// assert_eq!(Widening::at(0).space(&space).max_len, 3);
    /// assert_eq!(Widening::at(1).space(&space).max_len, 3 + (pool - 3).div_ceil(2));
    /// assert_eq!(Widening::at(2).space(&space).max_len, pool); // the whole pool
    /// ```
    pub fn space(self, space: &ActionSpace) -> Cow<'_, ActionSpace> {
        if self.steps == 0 || space.max_len >= space.pool.len() {
            return Cow::Borrowed(space);
        }
        let room = (space.pool.len() - space.max_len) as u64;
        let step = self.steps.min(WIDENING_STEPS) as u64;
        let mut wide = space.clone();
        wide.max_len += (room * step).div_ceil(WIDENING_STEPS as u64) as usize;
        Cow::Owned(wide)
    }

    /// Whether widening may move this l_max: the default `"half"` grows; a number the user
    /// set is a hard cap, and widening then lengthens the searches only.
    ///
    /// ```
    /// use plahx_core::plahx::{PlahxConfig, SubspaceLimit, Widening};
    /// assert!(Widening::moves(&PlahxConfig::default().max_subspace));
    /// assert!(!Widening::moves(&SubspaceLimit::Fixed(40)));
    /// ```
    pub fn moves(limit: &SubspaceLimit) -> bool {
        matches!(limit, SubspaceLimit::Half(_))
    }

    /// The width after a generation whose completed searches (`ran`) all ran under an
    /// unbounded f_global with `budget` expansions each. The generation asks for the next
    /// step when none found a plan and at least half exhausted their subspace below the
    /// budget; [`PATIENCE`] such generations in a row take it, and any other generation
    /// starts the count again.
    ///
    /// ```
    /// use plahx_core::plahx::{LocalResult, Widening, PATIENCE};
    /// use plahx_core::search::SearchStats;
    /// let ended_at = |expanded| LocalResult { stats: SearchStats { expanded, ..Default::default() }, ..Default::default() };
    /// let (exhausted, at_budget) = (ended_at(60), ended_at(768));
    /// let mut w = Widening::default();
    /// for _ in 0..PATIENCE {
    ///     assert_eq!(w.steps, 0);
    ///     w = w.after(&[&exhausted, &exhausted, &at_budget], 768);
    /// }
    /// assert_eq!(w.steps, 1);
    /// let mut w = Widening::default();
    /// for _ in 0..PATIENCE {
    ///     w = w.after(&[&exhausted, &at_budget, &at_budget], 768); // the budget ends them
    /// }
    /// assert_eq!(w.steps, 0);
    /// ```
    pub fn after(self, ran: &[&LocalResult], budget: u64) -> Widening {
        if self.steps >= WIDENING_STEPS || ran.is_empty() {
            return self;
        }
        let exhausted = ran.iter().filter(|r| r.stats.expanded < budget).count();
        let asks = ran.iter().all(|r| r.plan.is_none()) && 2 * exhausted >= ran.len();
        match (asks, self.streak + 1 >= PATIENCE) {
            (false, _) => Widening::at(self.steps),
            (true, false) => Widening {
                streak: self.streak + 1,
                ..self
            },
            (true, true) => Widening::at(self.steps + 1),
        }
    }
}
