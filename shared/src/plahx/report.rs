//! What a PLAHX run returns: the archive Π*, f_global over time, why it stopped, and the
//! paper's metrics under stable JSON keys.

use super::migration::MigrationRecord;
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

/// Limits of a whole run.
#[derive(Clone, Debug, Default)]
pub struct RunLimits {
    pub time: Option<Duration>,
    /// Set from outside (Ctrl-C) to stop.
    pub cancel: Option<Arc<AtomicBool>>,
}

/// Which search produced a plan.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PlanSource {
    Population {
        island: u32,
        individual: u32,
        generation: u32,
    },
    /// The full-action-space A* run after M generations with an empty archive.
    Fallback,
    /// The full-action-space A* bounded by the archive's best cost, run when the population
    /// phase ends with a plan not proven optimal.
    Polish,
    /// The islands were rescued with the greedy probe's plan (`rescue.rs`) and the population
    /// found nothing cheaper: the returned plan costs what the probe's did. Only the run's
    /// returned source says this; the archive keeps the search that found each plan.
    Probe,
}

/// A plan of the archive Π*.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArchivedPlan {
    pub plan: Vec<u32>,
    pub cost: u32,
    pub source: PlanSource,
    /// Seconds since the start of the run.
    pub seconds: f64,
}

/// Why the run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// |Π*| reached N_stop.
    ArchiveFull,
    /// M generations passed.
    Generations,
    /// The population phase spent its expansion budget (`population_expansions`).
    Effort,
    /// The best archived plan meets the admissible lower bound: it is optimal.
    Optimal,
    /// `stall_generations` generations in a row found no cheaper plan.
    Stalled,
    TimeLimit,
    Cancelled,
}

/// One point of f_global over time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoundPoint {
    pub seconds: f64,
    pub generation: u32,
    pub value: u32,
}

/// The paper's metrics of one run, under stable JSON keys.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PlahxReport {
    /// The returned plan (lowest cost in the archive), global action indices.
    pub plan: Option<Vec<u32>>,
    pub cost: Option<u32>,
    pub source: Option<PlanSource>,
    pub stop_reason: StopReason,
    pub fallback_used: bool,
    /// Grounding or the fallback's exhaustive search proved that no plan exists.
    pub proved_unsolvable: bool,
    /// |A|.
    pub ground_actions: usize,
    pub critical_actions: usize,
    /// l_max after clamping to the non-critical actions available.
    pub max_genome_length: usize,
    pub population: usize,
    pub islands: usize,
    /// Mean and max genome length l_i over all local searches.
    pub genome_length_mean: f64,
    pub genome_length_max: usize,
    /// Mean and max |A^(i)| (genome ∪ critical) over all local searches.
    pub subspace_mean: f64,
    pub subspace_max: usize,
    /// |Ā^(i)|: distinct actions applied in expanded nodes, averaged over local searches.
    pub effective_space_mean: f64,
    /// PSCR = |A| / (N_pop · max_j |A^(j)|).
    pub pscr: f64,
    pub generations: usize,
    pub local_searches: usize,
    /// Local searches answered by the memo of already-searched subspaces.
    pub local_searches_memoised: usize,
    /// Local searches not run because the run was stopping (archive full, time, Ctrl-C).
    pub local_searches_skipped: usize,
    /// Expansions, generated and evaluated states of all local searches; expansions of the
    /// fallback.
    pub expansions: u64,
    pub generated: u64,
    pub evaluated: u64,
    pub fallback_expansions: u64,
    /// Expansions of the polishing search (0 when it did not run).
    pub polish_expansions: u64,
    pub archive_size: usize,
    pub archive: Vec<ArchivedPlan>,
    pub f_global: Vec<BoundPoint>,
    /// Every migrant's journey (generation, source, destination, genome hash).
    pub migrations: Vec<MigrationRecord>,
    /// Plans reported by islands that failed the coordinator's re-validation (a bug or a
    /// hostile worker; they are never archived).
    pub rejected_plans: usize,
    /// Steps greedy action elimination removed from archived plans, summed.
    #[serde(default)]
    pub eliminated_steps: usize,
    pub conflicted_pairs: usize,
    /// The widest island's widening steps at the end (`widening.rs`; 0 = l_max and the local
    /// budget as configured).
    #[serde(default)]
    pub widening: u32,
    /// The cost of the greedy probe's plan when islands were rescued (`rescue.rs`): the
    /// population's plan is cheaper by what it improved.
    #[serde(default)]
    pub probe_cost: Option<u32>,
    /// The admissible lower bound used by `stop_at_optimum` (LM-cut of s_I).
    pub lower_bound: Option<u32>,
    pub cpu_seconds: f64,
    pub seconds: f64,
}

/// User + system CPU seconds of this process.
pub fn process_cpu_seconds() -> f64 {
    // SAFETY: getrusage writes into the zeroed struct we pass; RUSAGE_SELF is always valid.
    unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        if libc::getrusage(libc::RUSAGE_SELF, &mut u) != 0 {
            return 0.0;
        }
        let t = |tv: libc::timeval| tv.tv_sec as f64 + tv.tv_usec as f64 * 1e-6;
        t(u.ru_utime) + t(u.ru_stime)
    }
}

impl PlahxReport {
    /// The report of a run that has not started: sizes filled in, counters at zero.
    pub fn empty(
        task: &crate::ground::GroundTask,
        config: &super::PlahxConfig,
        space: &super::ActionSpace,
        lower_bound: Option<u32>,
    ) -> PlahxReport {
        PlahxReport {
            plan: None,
            cost: None,
            source: None,
            stop_reason: StopReason::Generations,
            fallback_used: false,
            proved_unsolvable: task.unsolvable.is_some(),
            ground_actions: task.actions.len(),
            critical_actions: space.critical.len(),
            max_genome_length: space.max_len,
            population: config.population,
            islands: config.islands,
            genome_length_mean: 0.0,
            genome_length_max: 0,
            subspace_mean: 0.0,
            subspace_max: 0,
            effective_space_mean: 0.0,
            pscr: 0.0,
            generations: 0,
            local_searches: 0,
            local_searches_memoised: 0,
            local_searches_skipped: 0,
            expansions: 0,
            generated: 0,
            evaluated: 0,
            fallback_expansions: 0,
            polish_expansions: 0,
            archive_size: 0,
            archive: Vec::new(),
            f_global: Vec::new(),
            migrations: Vec::new(),
            rejected_plans: 0,
            eliminated_steps: 0,
            conflicted_pairs: 0,
            widening: 0,
            probe_cost: None,
            lower_bound,
            cpu_seconds: 0.0,
            seconds: 0.0,
        }
    }
}
