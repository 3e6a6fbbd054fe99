//! Expansion budgets of a run: one local search, the whole population phase, and the
//! polishing search. Budgets are counted in expansions, never in seconds, so that a run ends
//! at the same point on a busy and on an idle machine.
//!
//! With `effort = "fixed"` they are the configured values. With `effort = "scaled"` they
//! follow the task. A subspace that holds a plan lets GBFS with preferred operators find it
//! in a few expansions per step (our full-space GBFS needs about six per step of hFF(s_I) on
//! the IPC sets), while a subspace that lacks an action makes a search wander until its
//! budget ends. The budget of a failing search is the price of a growth step, so the local
//! budget is small: a base, a few expansions per step of the relaxed plan of s_I and per two
//! actions of |A|, capped by `local_expansions`. Polishing gets one local budget (a cheap
//! attempt; the population's A* under f_global improves plans instead). The population
//! budget is the configured one per [`MEMBERS_PER_POPULATION_BUDGET`] members, so that a
//! larger population gets as many generations, not fewer. DESIGN.md ("PLAHX at scale") gives
//! the measurements behind the factors.

use super::config::{Effort, PlahxConfig};
use super::guidance::Guidance;

/// The local budget every task gets.
pub const LOCAL_BASE: u64 = 500;
/// Local expansions per step of the relaxed plan of s_I.
pub const LOCAL_PER_STEP: u64 = 10;
/// One local expansion per this many ground actions.
pub const ACTIONS_PER_EXPANSION: u64 = 2;
/// An improving search gets the local budget divided by this: an A* expansion evaluates
/// every successor (about ten hFF calls on the IPC sets) where a lazy GBFS expansion makes
/// one, and the A* searches under f_global dominated the run time after the first plan.
pub const IMPROVE_DIVISOR: u64 = 2;
/// `population_expansions` is meant for this many members (the paper's N_pop); with
/// scaled effort a larger population gets it once per this many members, rounded up.
pub const MEMBERS_PER_POPULATION_BUDGET: u64 = 20;
/// Local budgets the polishing search gets.
pub const POLISH_PER_LOCAL: u64 = 1;

/// The budgets of one run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Budgets {
    /// One local search while no plan exists.
    pub local: u64,
    /// One local search once a plan exists (under f_global).
    pub improve: u64,
    /// All local searches together (0 = unlimited).
    pub population: u64,
    /// The polishing search (0 = none).
    pub polish: u64,
}

impl Budgets {
    /// The budgets of `config` for a task of `actions` ground actions with this guidance.
    ///
    /// ```
    /// use plahx_core::plahx::{Budgets, Guidance, PlahxConfig};
    /// let guide = Guidance { h_ff: Some(60), ..Guidance::default() };
    /// let fixed = Budgets::new(&PlahxConfig::paper(), &guide, 1000);
    /// assert_eq!((fixed.local, fixed.population), (10_000, 200_000));
    /// let scaled = Budgets::new(&PlahxConfig::default(), &guide, 1000);
    /// assert_eq!(scaled.local, 500 + 600 + 500);
    /// let huge = Budgets::new(&PlahxConfig::default(), &guide, 100_000);
    /// assert_eq!(huge.local, 10_000); // capped by local_expansions
    /// assert_eq!(scaled.population, 200_000);
    /// let crowd = PlahxConfig { population: 80, ..PlahxConfig::default() };
    /// assert_eq!(Budgets::new(&crowd, &guide, 1000).population, 800_000);
    /// assert_eq!(scaled.local_under(u32::MAX), scaled.local); // no plan yet
    /// assert_eq!(scaled.local_under(40), scaled.local / 2); // improving under f_global = 40
    /// ```
    pub fn new(config: &PlahxConfig, guidance: &Guidance, actions: usize) -> Budgets {
        let fixed = Budgets {
            local: config.local_expansions,
            improve: config.local_expansions,
            population: config.population_expansions,
            polish: config.polish_expansions,
        };
        if config.effort == Effort::Fixed {
            return fixed;
        }
        let steps = guidance.h_ff.unwrap_or(0) as u64;
        let local = (LOCAL_BASE
            + LOCAL_PER_STEP.saturating_mul(steps)
            + actions as u64 / ACTIONS_PER_EXPANSION)
            .min(fixed.local)
            .max(1);
        Budgets {
            local,
            improve: (local / IMPROVE_DIVISOR).max(1),
            population: fixed.population.saturating_mul(
                (config.population as u64)
                    .div_ceil(MEMBERS_PER_POPULATION_BUDGET)
                    .max(1),
            ),
            polish: fixed.polish.min(POLISH_PER_LOCAL.saturating_mul(local)),
        }
    }

    /// One local search's budget in a generation that starts at f_global = `bound`.
    pub fn local_under(&self, bound: u32) -> u64 {
        if bound == u32::MAX {
            self.local
        } else {
            self.improve
        }
    }
}
