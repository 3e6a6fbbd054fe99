//! Expansion budgets of a run: one local search, the whole population phase, and the
//! polishing search. Budgets are counted in expansions, never in seconds, so that a run ends
//! at the same point on a busy and on an idle machine.
//!
//! With `effort = "fixed"` they are the configured values. With `effort = "scaled"` they
//! follow the task: a plan is roughly hFF(s_I) steps long, and a search in a subspace that
//! holds one needs a few expansions per step and per branch, so the local budget grows with
//! hFF(s_I) and the population budget with the local one. The configured values act as
//! floors (small tasks keep the fixed budgets); DESIGN.md gives the measurements behind the
//! factors.

use super::config::{Effort, PlahxConfig};
use super::guidance::Guidance;

/// Expansions per step of the relaxed plan of s_I that one local search may spend.
pub const LOCAL_PER_STEP: u64 = 200;
/// Local-search budgets the whole population phase may spend.
pub const POPULATION_PER_LOCAL: u64 = 20;

/// The budgets of one run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Budgets {
    /// One local search.
    pub local: u64,
    /// All local searches together (0 = unlimited).
    pub population: u64,
    /// The polishing search (0 = none).
    pub polish: u64,
}

impl Budgets {
    /// The budgets of `config` for a task with this guidance.
    ///
    /// ```
    /// use plahx_core::plahx::{Budgets, Guidance, PlahxConfig};
    /// let guide = Guidance { h_ff: Some(300), ..Guidance::default() };
    /// let fixed = Budgets::new(&PlahxConfig::paper(), &guide);
    /// assert_eq!((fixed.local, fixed.population), (10_000, 200_000));
    /// let scaled = Budgets::new(&PlahxConfig::default(), &guide);
    /// assert!(scaled.local > fixed.local && scaled.population > fixed.population);
    /// ```
    pub fn new(config: &PlahxConfig, guidance: &Guidance) -> Budgets {
        let fixed = Budgets {
            local: config.local_expansions,
            population: config.population_expansions,
            polish: config.polish_expansions,
        };
        if config.effort == Effort::Fixed {
            return fixed;
        }
        let steps = guidance.h_ff.unwrap_or(0) as u64 + 1;
        let local = fixed.local.max(LOCAL_PER_STEP.saturating_mul(steps));
        let scale = |floor: u64, v: u64| if floor == 0 { 0 } else { floor.max(v) };
        Budgets {
            local,
            population: scale(
                fixed.population,
                POPULATION_PER_LOCAL.saturating_mul(local),
            ),
            polish: scale(fixed.polish, local),
        }
    }
}
