//! The in-process driver: the coordinator's role (archive, f_global, termination, fallback)
//! and the islands' generations, with local searches spread over a rayon pool.
//!
//! Generations run in lockstep: signals published in generation m are collected at the start
//! of generation m + 1. With the default [`BoundSharing::Generation`], every local search of a
//! generation is bounded by f_global as it stood at the generation's start, so a run depends
//! only on the seed, not on the number of threads. With [`BoundSharing::Immediate`] and more
//! than one thread, concurrent searches read f_global while others lower it, and the plan may
//! differ between runs (it is still validated).

use super::config::{BoundSharing, ConflictMode, PlahxConfig};
use super::exchange::{InProcessHub, IslandLink, Signal};
use super::genome::ActionSpace;
use super::island::Island;
use super::local::{local_search, Fitness, LocalResult};
use crate::ground::GroundTask;
use crate::heuristic::{FfHeuristic, Heuristic, LmCut};
use crate::search::{
    astar, Limits, Outcome, SearchOptions, SearchResult, SearchStats, SearchTask, SharedBound,
};
use rayon::prelude::*;
use rustc_hash::FxHashMap;
use serde::{Deserialize, Serialize};
use std::hash::{Hash, Hasher};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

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
    pub conflicted_pairs: usize,
    /// The admissible lower bound used by `stop_at_optimum` (LM-cut of s_I).
    pub lower_bound: Option<u32>,
    pub cpu_seconds: f64,
    pub seconds: f64,
}

/// A* + hFF over every action, as the fallback and the polishing search run it.
struct FullSearch<'a> {
    task: &'a GroundTask,
    deadline: Option<Instant>,
    cancel: &'a Arc<AtomicBool>,
    started: Instant,
}

impl FullSearch<'_> {
    /// Runs under an optional cost bound and expansion budget; a plan found is archived with
    /// `source` and recorded in f_global.
    fn run(
        &self,
        bound: Option<u32>,
        expansions: Option<u64>,
        source: PlanSource,
        report: &mut PlahxReport,
    ) -> SearchResult {
        let view = SearchTask::new(self.task);
        let mut h = FfHeuristic::new(&view);
        let options = SearchOptions {
            limits: Limits {
                time: self
                    .deadline
                    .map(|d| d.saturating_duration_since(Instant::now())),
                expansions,
                ..Default::default()
            },
            bound: bound.map(SharedBound::new),
            cancel: Some(self.cancel.clone()),
            ..SearchOptions::default()
        };
        let r = astar(&view, &mut h, &options);
        report.generated += r.stats.generated;
        report.evaluated += r.stats.evaluated;
        if let Outcome::Solved { plan, cost } = &r.outcome {
            let seconds = self.started.elapsed().as_secs_f64();
            report.f_global.push(BoundPoint {
                seconds,
                generation: report.generations as u32,
                value: *cost,
            });
            report.archive.push(ArchivedPlan {
                plan: plan.clone(),
                cost: *cost,
                source,
                seconds,
            });
        }
        r
    }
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

fn subspace_key(subspace: &[u32]) -> u64 {
    let mut h = rustc_hash::FxHasher::default();
    subspace.hash(&mut h);
    h.finish()
}

/// Runs PLAHX on a ground task.
///
/// ```
/// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
/// use plahx_core::plahx::{run, PlahxConfig, RunLimits};
/// # let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) :effect (and (at ?y) (not (at ?x)))))");
/// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c d) (:init (at a) (link a b) (link b c) (link c d) (link b a) (link c b)) (:goal (at d)))");
/// let g = ground(&parse_task(&d, &p).unwrap().0);
/// let report = run(&g, &PlahxConfig::default(), &RunLimits::default()).unwrap();
/// assert_eq!(report.cost, Some(3));
/// ```
pub fn run(
    task: &GroundTask,
    config: &PlahxConfig,
    limits: &RunLimits,
) -> Result<PlahxReport, String> {
    config.check()?;
    let started = Instant::now();
    let cpu_started = process_cpu_seconds();
    let l_max = config.max_subspace.resolve(task.actions.len());
    let space = ActionSpace::new(task, l_max);
    let n_islands = config.islands;
    let hub = InProcessHub::new(n_islands);
    let mut islands: Vec<Island> = (0..n_islands)
        .map(|k| {
            let size =
                config.population / n_islands + usize::from(k < config.population % n_islands);
            Island::new(k as u32, size, &space, config)
        })
        .collect();
    let pool = if config.threads > 1 {
        Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(config.threads)
                .build()
                .map_err(|e| format!("cannot start {} threads: {e}", config.threads))?,
        )
    } else {
        None
    };
    let external_cancel = limits.cancel.clone().unwrap_or_default();
    let stop = Arc::new(AtomicBool::new(false));
    let memo: Mutex<FxHashMap<u64, (u32, Fitness)>> = Mutex::new(FxHashMap::default());
    let deadline = limits.time.map(|t| started + t);
    let out_of_time = || deadline.is_some_and(|d| Instant::now() >= d);

    let mut report = PlahxReport {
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
        islands: n_islands,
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
        conflicted_pairs: 0,
        lower_bound: None,
        cpu_seconds: 0.0,
        seconds: 0.0,
    };
    let (mut sum_genome, mut sum_subspace, mut sum_effective, mut searched) =
        (0usize, 0usize, 0usize, 0usize);
    // LM-cut of s_I over all actions: no plan is cheaper.
    let lower_bound = if config.stop_at_optimum && task.unsolvable.is_none() {
        let view = SearchTask::new(task);
        LmCut::new(&view).evaluate(&view.initial_state())
    } else {
        None
    };
    report.lower_bound = lower_bound;

    if task.unsolvable.is_none() {
        for generation in 1..=config.generations {
            if external_cancel.load(Ordering::Relaxed) {
                report.stop_reason = StopReason::Cancelled;
                break;
            }
            if out_of_time() {
                report.stop_reason = StopReason::TimeLimit;
                break;
            }
            report.generations = generation;
            for isl in islands.iter_mut() {
                if isl.absorb(hub.collect(isl.id), generation, config) {
                    stop.store(true, Ordering::Relaxed);
                }
            }
            let jobs: Vec<(usize, usize, &[u32])> = islands
                .iter()
                .enumerate()
                .flat_map(|(k, isl)| {
                    isl.members
                        .iter()
                        .enumerate()
                        .map(move |(i, m)| (k, i, m.genome.as_slice()))
                })
                .collect();
            let found = AtomicUsize::new(report.archive.len());
            let generation_bound = hub.bound().get();
            let spent = AtomicU64::new(report.expansions);
            let budget = config.population_expansions;
            let over_budget = || budget > 0 && spent.load(Ordering::Relaxed) >= budget;
            let job = |&(_, _, genome): &(usize, usize, &[u32])| -> (LocalResult, usize) {
                let subspace = space.subspace(genome);
                let skipped = LocalResult {
                    plan: None,
                    fitness: Fitness::UNKNOWN,
                    subspace_size: subspace.len(),
                    stats: SearchStats::default(),
                    memoised: false,
                    skipped: true,
                    events: Vec::new(),
                };
                if stop.load(Ordering::Relaxed)
                    || external_cancel.load(Ordering::Relaxed)
                    || out_of_time()
                    || over_budget()
                {
                    stop.store(true, Ordering::Relaxed);
                    return (skipped, genome.len());
                }
                let key = subspace_key(&subspace);
                let bound_now = match config.bound_sharing {
                    BoundSharing::Generation => generation_bound,
                    BoundSharing::Immediate => hub.bound().get(),
                };
                if let Some(&(bound_then, fitness)) = memo.lock().expect("memo lock").get(&key) {
                    if bound_now <= bound_then {
                        let memo_hit = LocalResult {
                            fitness,
                            memoised: true,
                            skipped: false,
                            ..skipped
                        };
                        return (memo_hit, genome.len());
                    }
                }
                let own_bound;
                let bound = match config.bound_sharing {
                    BoundSharing::Generation => {
                        own_bound = SharedBound::new(generation_bound);
                        &own_bound
                    }
                    BoundSharing::Immediate => hub.bound(),
                };
                let r = local_search(
                    task,
                    &subspace,
                    bound,
                    config.local_expansions,
                    &stop,
                    config.conflicts == ConflictMode::Search,
                );
                spent.fetch_add(r.stats.expanded, Ordering::Relaxed);
                if r.stats.expanded > 0 || r.plan.is_some() || r.fitness.score == u32::MAX {
                    memo.lock()
                        .expect("memo lock")
                        .insert(key, (bound_now, r.fitness));
                }
                if r.plan.is_some()
                    && found.fetch_add(1, Ordering::Relaxed) + 1 >= config.stop_after
                {
                    stop.store(true, Ordering::Relaxed);
                }
                (r, genome.len())
            };
            let results: Vec<(LocalResult, usize)> = match &pool {
                Some(p) => p.install(|| jobs.par_iter().map(job).collect()),
                None => jobs.iter().map(job).collect(),
            };
            for (r, genome_len) in &results {
                if r.memoised {
                    report.local_searches_memoised += 1;
                    continue;
                }
                if r.skipped {
                    report.local_searches_skipped += 1;
                    continue;
                }
                searched += 1;
                sum_genome += genome_len;
                sum_subspace += r.subspace_size;
                sum_effective += r.stats.distinct_applied_actions;
                report.genome_length_max = report.genome_length_max.max(*genome_len);
                report.subspace_max = report.subspace_max.max(r.subspace_size);
                report.expansions += r.stats.expanded;
                report.generated += r.stats.generated;
                report.evaluated += r.stats.evaluated;
            }
            let mut offset = 0;
            for isl in islands.iter_mut() {
                let n = isl.members.len();
                let mine: Vec<LocalResult> = results[offset..offset + n]
                    .iter()
                    .map(|(r, _)| r.clone())
                    .collect();
                offset += n;
                isl.finish_generation(generation, &mine, task, &space, config, &hub);
            }
            for s in hub.collect_coordinator() {
                if let Signal::PlanFound {
                    from,
                    individual,
                    generation,
                    cost,
                    plan,
                } = s
                {
                    if report.archive.iter().any(|a| a.plan == plan) {
                        continue;
                    }
                    let best_before = report.archive.iter().map(|a| a.cost).min();
                    let seconds = started.elapsed().as_secs_f64();
                    if best_before.is_none_or(|b| cost < b) {
                        report.f_global.push(BoundPoint {
                            seconds,
                            generation,
                            value: cost,
                        });
                    }
                    report.archive.push(ArchivedPlan {
                        plan,
                        cost,
                        source: PlanSource::Population {
                            island: from,
                            individual,
                            generation,
                        },
                        seconds,
                    });
                }
            }
            if report.archive.len() >= config.stop_after {
                report.stop_reason = StopReason::ArchiveFull;
                hub.broadcast(Signal::Stop);
                break;
            }
            let best = report.archive.iter().map(|a| a.cost).min();
            if let (Some(best), Some(lb)) = (best, lower_bound) {
                if best <= lb {
                    report.stop_reason = StopReason::Optimal;
                    hub.broadcast(Signal::Stop);
                    break;
                }
            }
            if external_cancel.load(Ordering::Relaxed) {
                report.stop_reason = StopReason::Cancelled;
                break;
            }
            if out_of_time() {
                report.stop_reason = StopReason::TimeLimit;
                break;
            }
            if config.population_expansions > 0 && report.expansions >= config.population_expansions
            {
                report.stop_reason = StopReason::Effort;
                break;
            }
            stop.store(false, Ordering::Relaxed);
        }
    }
    report.conflicted_pairs = islands
        .iter()
        .map(|i| i.recorder.conflicted_pairs())
        .max()
        .unwrap_or(0);
    report.local_searches = searched;
    if searched > 0 {
        report.genome_length_mean = sum_genome as f64 / searched as f64;
        report.subspace_mean = sum_subspace as f64 / searched as f64;
        report.effective_space_mean = sum_effective as f64 / searched as f64;
    }
    if report.subspace_max > 0 {
        report.pscr =
            task.actions.len() as f64 / (config.population as f64 * report.subspace_max as f64);
    }

    // The fallback completes the method when M generations found nothing; a run stopped by
    // the time limit or Ctrl-C has no time left for it.
    let may_fall_back = matches!(
        report.stop_reason,
        StopReason::Generations | StopReason::Effort
    );
    let full_search = FullSearch {
        task,
        deadline,
        cancel: &external_cancel,
        started,
    };
    if report.archive.is_empty() && config.fallback && may_fall_back && task.unsolvable.is_none() {
        report.fallback_used = true;
        let r = full_search.run(None, None, PlanSource::Fallback, &mut report);
        report.fallback_expansions = r.stats.expanded;
        match r.outcome {
            Outcome::Limit(_) => report.stop_reason = StopReason::TimeLimit,
            Outcome::Cancelled => report.stop_reason = StopReason::Cancelled,
            Outcome::Exhausted => report.proved_unsolvable = true,
            Outcome::Solved { .. } | Outcome::BoundExhausted => {}
        }
    }
    // Polish: one full-space A* that may only return a plan cheaper than the best archived
    // one (nodes with f ≥ that cost are pruned), within its own expansion budget.
    let best_cost = report.archive.iter().map(|a| a.cost).min();
    let proven = matches!((best_cost, lower_bound), (Some(b), Some(lb)) if b <= lb);
    let polishable = matches!(
        report.stop_reason,
        StopReason::ArchiveFull | StopReason::Generations | StopReason::Effort
    ) && !report.fallback_used;
    if let (Some(best), true) = (
        best_cost,
        config.polish_expansions > 0 && polishable && !proven,
    ) {
        let r = full_search.run(
            Some(best),
            Some(config.polish_expansions),
            PlanSource::Polish,
            &mut report,
        );
        report.polish_expansions = r.stats.expanded;
        // Otherwise the archive's plan stands: none cheaper, or none within the budget.
        if r.outcome == Outcome::Cancelled {
            report.stop_reason = StopReason::Cancelled;
        }
    }
    report.archive_size = report.archive.len();
    if let Some(best) = report.archive.iter().min_by_key(|a| a.cost) {
        report.plan = Some(best.plan.clone());
        report.cost = Some(best.cost);
        report.source = Some(best.source.clone());
    }
    report.cpu_seconds = process_cpu_seconds() - cpu_started;
    report.seconds = started.elapsed().as_secs_f64();
    Ok(report)
}
