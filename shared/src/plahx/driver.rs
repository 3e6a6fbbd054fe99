//! The coordinator's role, the same in one process and in the cluster: the archive Π*,
//! f_global, routing, termination, then the fallback and polishing searches. It drives any
//! [`Archipelago`] in lockstep: generation m starts with the bound as it stood when m − 1
//! ended and with the mail routed at that barrier, so a run depends only on its seed and
//! configuration, not on threads, processes or where each island lives.
//!
//! Islands are not trusted: every plan they report is re-simulated on the ground task, and
//! its cost recomputed, before it enters the archive.

use super::archipelago::{Archipelago, LocalArchipelago};
use super::config::{FallbackSearch, PlahxConfig};
use super::effort::Budgets;
use super::error::PlahxError;
use super::guidance::Guidance;
use super::island::{needs_guidance, IslandContext};
use super::migration::Router;
use super::report::{
    process_cpu_seconds, ArchivedPlan, BoundPoint, PlahxReport, PlanSource, RunLimits, StopReason,
};
use super::rescue::greedy_probe;
use super::signal::{GenerationStats, GenerationStep, IslandId, IslandReport, OutputSignal};
use super::widening::Widening;
use crate::ground::GroundTask;
use crate::heuristic::{FfHeuristic, Heuristic, LmCut};
use crate::search::{
    astar, eliminate_redundant_actions, gbfs, Limits, Outcome, SearchOptions, SearchResult,
    SearchTask, SharedBound,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Runs PLAHX on a ground task, every island in this process.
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
) -> Result<PlahxReport, PlahxError> {
    config.check()?;
    let cancel = limits.cancel.clone().unwrap_or_default();
    let driver = Driver::new(task, config, limits);
    let ctx =
        IslandContext::with_guidance(task, config, driver.guidance().clone()).with_cancel(cancel);
    let mut islands = LocalArchipelago::new(&ctx)?;
    driver.run(&mut islands)
}

/// Watches a run as it happens (progress lines, the cluster's events and journal).
pub trait RunObserver {
    /// Generation `generation` ended with f_global `bound` (`u32::MAX`: no plan yet).
    fn generation(&mut self, _generation: u32, _bound: u32, _archive: usize) {}
    /// A plan entered the archive.
    fn plan_archived(&mut self, _plan: &ArchivedPlan) {}
}

/// The coordinator's state for one run.
pub struct Driver<'t> {
    observer: Option<Box<dyn RunObserver + 't>>,
    task: &'t GroundTask,
    /// The search view over every action (plan elimination, fallback, polishing).
    view: SearchTask<'t>,
    config: &'t PlahxConfig,
    started: Instant,
    cpu_started: f64,
    deadline: Option<Instant>,
    cancel: Arc<AtomicBool>,
    router: Router,
    /// LM-cut of s_I over all actions: no plan is cheaper.
    lower_bound: Option<u32>,
    guidance: Guidance,
    budgets: Budgets,
    /// The last generation that lowered f_global (for `stall_generations`).
    last_improvement: u32,
    report: PlahxReport,
    totals: GenerationStats,
}

impl<'t> Driver<'t> {
    pub fn new(task: &'t GroundTask, config: &'t PlahxConfig, limits: &RunLimits) -> Driver<'t> {
        let started = Instant::now();
        let view = SearchTask::new(task);
        let l_max = config.max_subspace.resolve(task.actions.len());
        let space = super::genome::ActionSpace::new(task, l_max);
        let guidance = if needs_guidance(config) {
            Guidance::new(task)
        } else {
            Guidance::default()
        };
        let lower_bound = if !config.stop_at_optimum || task.unsolvable.is_some() {
            None
        } else if needs_guidance(config) {
            guidance.lmcut
        } else {
            LmCut::new(&view).evaluate(&view.initial_state())
        };
        let budgets = Budgets::new(config, &guidance, task.actions.len());
        Driver {
            observer: None,
            task,
            view,
            config,
            started,
            cpu_started: process_cpu_seconds(),
            deadline: limits.time.map(|t| started + t),
            cancel: limits.cancel.clone().unwrap_or_default(),
            router: Router::new(
                config.topology.clone(),
                config.migration,
                config.islands as u32,
            ),
            lower_bound,
            guidance,
            budgets,
            last_improvement: 0,
            report: PlahxReport::empty(task, config, &space, lower_bound),
            totals: GenerationStats::default(),
        }
    }

    /// The relaxed plan and landmarks of s_I (empty unless the configuration uses them);
    /// in-process islands share the driver's copy.
    pub fn guidance(&self) -> &Guidance {
        &self.guidance
    }

    /// The run's expansion budgets.
    pub fn budgets(&self) -> Budgets {
        self.budgets
    }

    /// Reports generations and archived plans to `observer` as they happen.
    pub fn observed(mut self, observer: Box<dyn RunObserver + 't>) -> Driver<'t> {
        self.observer = Some(observer);
        self
    }

    /// The whole run: population phase, then fallback and polishing as configured.
    pub fn run(mut self, islands: &mut dyn Archipelago) -> Result<PlahxReport, PlahxError> {
        if self.task.unsolvable.is_none() {
            self.report.stop_reason = self.population_phase(islands)?;
        }
        self.summarise_population();
        self.fall_back();
        self.polish();
        Ok(self.finish())
    }

    /// f_global: the cost of the best archived plan.
    pub fn bound(&self) -> u32 {
        self.report
            .archive
            .iter()
            .map(|a| a.cost)
            .min()
            .unwrap_or(u32::MAX)
    }

    fn population_phase(
        &mut self,
        islands: &mut dyn Archipelago,
    ) -> Result<StopReason, PlahxError> {
        for generation in 1..=self.config.generations as u32 {
            if let Some(stop) = self.interrupted() {
                return Ok(stop);
            }
            self.report.generations = generation as usize;
            let step = GenerationStep {
                generation,
                bound: self.bound(),
                time_left: self
                    .deadline
                    .map(|d| d.saturating_duration_since(Instant::now())),
            };
            let reports = islands.evolve(&step, self.router.take_mail())?;
            self.absorb(generation, reports, &islands.island_ids())?;
            let (bound, size) = (self.bound(), self.report.archive.len());
            if let Some(o) = &mut self.observer {
                o.generation(generation, bound, size);
            }
            if let Some(stop) = self.stop_after_generation() {
                return Ok(stop);
            }
        }
        Ok(StopReason::Generations)
    }

    /// Ctrl-C or the clock.
    fn interrupted(&self) -> Option<StopReason> {
        if self.cancel.load(Ordering::Relaxed) {
            Some(StopReason::Cancelled)
        } else if self.deadline.is_some_and(|d| Instant::now() >= d) {
            Some(StopReason::TimeLimit)
        } else {
            None
        }
    }

    fn stop_after_generation(&self) -> Option<StopReason> {
        let best = self.bound();
        let n_stop = self.config.stop_after;
        if n_stop > 0 && self.report.archive.len() >= n_stop {
            return Some(StopReason::ArchiveFull);
        }
        if self.lower_bound.is_some_and(|lb| best <= lb) {
            return Some(StopReason::Optimal);
        }
        if let Some(stop) = self.interrupted() {
            return Some(stop);
        }
        let budget = self.budgets.population;
        if budget > 0 && self.totals.expanded >= budget {
            return Some(StopReason::Effort);
        }
        let stall = self.config.stall_generations as u32;
        if stall > 0
            && best < u32::MAX
            && self.report.generations as u32 >= self.last_improvement + stall
        {
            return Some(StopReason::Stalled);
        }
        None
    }

    /// Takes one generation's reports: statistics, plans into the archive, signals routed.
    fn absorb(
        &mut self,
        generation: u32,
        mut reports: Vec<IslandReport>,
        ids: &[IslandId],
    ) -> Result<(), PlahxError> {
        reports.sort_by_key(|r| r.island);
        if let Some(missing) = ids
            .iter()
            .find(|&&id| reports.binary_search_by_key(&id, |r| r.island).is_err())
        {
            return Err(PlahxError::Island {
                island: *missing,
                reason: format!("no report for generation {generation}"),
            });
        }
        for r in reports {
            self.totals.absorb(&r.stats);
            for out in r.outputs {
                match out {
                    OutputSignal::PlanFound {
                        individual,
                        generation,
                        plan,
                        ..
                    } => self.archive_population_plan(r.island, individual, generation, plan),
                    OutputSignal::Migrants {
                        generation,
                        migrants,
                    } => self.router.migrants(r.island, generation, migrants),
                    OutputSignal::ConflictDeltas { generation, events } => {
                        self.router.conflict_deltas(r.island, generation, events)
                    }
                }
            }
        }
        Ok(())
    }

    /// Archives a plan an island reported, after checking it on the ground task.
    fn archive_population_plan(
        &mut self,
        island: IslandId,
        individual: u32,
        generation: u32,
        plan: Vec<u32>,
    ) {
        let Some(cost) = self.checked_cost(&plan) else {
            tracing::error!(
                island,
                individual,
                generation,
                "island reported an invalid plan; rejected"
            );
            self.report.rejected_plans += 1;
            return;
        };
        let source = PlanSource::Population {
            island,
            individual,
            generation,
        };
        self.archive(plan, cost, source, generation);
    }

    /// The plan's cost if it is executable from s_I and reaches the goal.
    fn checked_cost(&self, plan: &[u32]) -> Option<u32> {
        if plan.iter().any(|&a| a as usize >= self.task.actions.len()) {
            return None;
        }
        let end = self.task.simulate(plan).ok()?;
        if !self.task.is_goal(&end) {
            return None;
        }
        Some(self.plan_cost(plan))
    }

    fn plan_cost(&self, plan: &[u32]) -> u32 {
        plan.iter()
            .map(|&a| self.task.actions[a as usize].cost)
            .fold(0u32, u32::saturating_add)
    }

    /// Adds a plan (without its redundant steps, when configured) to Π* unless it is there
    /// already; a cheaper plan lowers f_global.
    fn archive(&mut self, plan: Vec<u32>, cost: u32, source: PlanSource, generation: u32) {
        let (plan, cost) = if self.config.eliminate_redundant {
            let short = eliminate_redundant_actions(&self.view, &plan);
            let short_cost = self.plan_cost(&short);
            self.report.eliminated_steps += plan.len() - short.len();
            (short, short_cost)
        } else {
            (plan, cost)
        };
        if self.report.archive.iter().any(|a| a.plan == plan) {
            return;
        }
        let seconds = self.started.elapsed().as_secs_f64();
        if cost < self.bound() {
            self.last_improvement = generation;
            self.report.f_global.push(BoundPoint {
                seconds,
                generation,
                value: cost,
            });
        }
        let entry = ArchivedPlan {
            plan,
            cost,
            source,
            seconds,
        };
        if let Some(o) = &mut self.observer {
            o.plan_archived(&entry);
        }
        self.report.archive.push(entry);
    }

    fn summarise_population(&mut self) {
        let (t, r) = (&self.totals, &mut self.report);
        r.local_searches = t.searched as usize;
        r.local_searches_memoised = t.memoised as usize;
        r.local_searches_skipped = t.skipped as usize;
        r.expansions = t.expanded;
        r.generated = t.generated;
        r.evaluated = t.evaluated;
        r.genome_length_max = t.genome_len_max as usize;
        r.subspace_max = t.subspace_max as usize;
        r.conflicted_pairs = t.conflicted_pairs as usize;
        r.widening = t.widening;
        if t.searched > 0 {
            let n = t.searched as f64;
            r.genome_length_mean = t.genome_len_sum as f64 / n;
            r.subspace_mean = t.subspace_sum as f64 / n;
            r.effective_space_mean = t.effective_sum as f64 / n;
        }
        if r.subspace_max > 0 {
            r.pscr = self.task.actions.len() as f64
                / (self.config.population as f64 * r.subspace_max as f64);
        }
    }

    /// The fallback completes the method when the population phase found nothing; a run
    /// stopped by the clock or Ctrl-C has no time left for it.
    fn fall_back(&mut self) {
        let may = matches!(
            self.report.stop_reason,
            StopReason::Generations | StopReason::Effort | StopReason::Stalled
        );
        if !(self.report.archive.is_empty()
            && self.config.fallback
            && may
            && self.task.unsolvable.is_none())
        {
            return;
        }
        self.report.fallback_used = true;
        let greedy = self.config.fallback_search == FallbackSearch::Gbfs;
        let r = self.full_search(None, None, greedy, PlanSource::Fallback);
        self.report.fallback_expansions = r.stats.expanded;
        match r.outcome {
            Outcome::Limit(_) => self.report.stop_reason = StopReason::TimeLimit,
            Outcome::Cancelled => self.report.stop_reason = StopReason::Cancelled,
            Outcome::Exhausted => self.report.proved_unsolvable = true,
            Outcome::Solved { .. } | Outcome::BoundExhausted => {}
        }
    }

    /// One full-space A* that may only return a plan cheaper than the best archived one
    /// (nodes with f ≥ that cost are pruned), within its own expansion budget.
    fn polish(&mut self) {
        let best = self.bound();
        let proven = self.lower_bound.is_some_and(|lb| best <= lb);
        let polishable = matches!(
            self.report.stop_reason,
            StopReason::ArchiveFull
                | StopReason::Generations
                | StopReason::Effort
                | StopReason::Stalled
        ) && !self.report.fallback_used;
        if best == u32::MAX || proven || !polishable || self.budgets.polish == 0 {
            return;
        }
        // Islands that widened found their searches too short for the task; so is this one.
        let budget = Widening::at(self.totals.widening).scaled(self.budgets.polish);
        let r = self.full_search(Some(best), Some(budget), false, PlanSource::Polish);
        self.report.polish_expansions = r.stats.expanded;
        if r.outcome == Outcome::Cancelled {
            self.report.stop_reason = StopReason::Cancelled;
        }
    }

    /// A* + hFF (or lazy GBFS + hFF with preferred operators when `greedy`) over every
    /// action under an optional cost bound and expansion budget; a plan found is archived
    /// with `source`.
    fn full_search(
        &mut self,
        bound: Option<u32>,
        expansions: Option<u64>,
        greedy: bool,
        source: PlanSource,
    ) -> SearchResult {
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
            preferred_operators: greedy,
            ..SearchOptions::default()
        };
        let mut h = FfHeuristic::new(&self.view);
        let r = if greedy {
            gbfs(&self.view, &mut h, &options)
        } else {
            astar(&self.view, &mut h, &options)
        };
        self.report.generated += r.stats.generated;
        self.report.evaluated += r.stats.evaluated;
        if let Outcome::Solved { plan, cost } = &r.outcome {
            let generation = self.report.generations as u32;
            self.archive(plan.clone(), *cost, source, generation);
        }
        r
    }

    fn finish(mut self) -> PlahxReport {
        self.report.probe_cost = self.rescued_with();
        let best = self.report.archive.iter().min_by_key(|a| a.cost).cloned();
        if let Some(best) = best {
            let replayed = self.replays_probe(&best.source, best.cost);
            let r = &mut self.report;
            r.plan = Some(best.plan);
            r.cost = Some(best.cost);
            r.source = Some(if replayed {
                PlanSource::Probe
            } else {
                best.source
            });
        }
        let r = &mut self.report;
        r.archive_size = r.archive.len();
        r.migrations = self.router.into_log();
        r.cpu_seconds = process_cpu_seconds() - self.cpu_started;
        r.seconds = self.started.elapsed().as_secs_f64();
        self.report
    }

    /// Whether a plan of `cost` from `source` is the probe's plan found again: it came from a
    /// rescued member (the last of its island) in the generation after the rescue, and costs
    /// no less than the probe's. A member the rescue did not touch that found a plan as cheap
    /// found it on its own; so did any later generation.
    fn replays_probe(&self, source: &PlanSource, cost: u32) -> bool {
        let PlanSource::Population {
            island,
            individual,
            generation,
        } = *source
        else {
            return false;
        };
        let sizes = super::archipelago::island_sizes(self.config.population, self.config.islands);
        let last = sizes
            .get(island as usize)
            .is_some_and(|&n| individual as usize + 1 == n);
        last && generation == self.config.rescue_after + 1
            && self.report.probe_cost.is_some_and(|probe| cost >= probe)
    }

    /// The cost of the probe plan the islands were rescued with (`rescue.rs`), if they were:
    /// the run went past generation `rescue_after` without a plan from it or before it. The
    /// islands computed the probe themselves (in workers, perhaps); it is the same here.
    fn rescued_with(&self) -> Option<u32> {
        let after = self.config.rescue_after;
        let planless = |g: u32| self.report.f_global.iter().all(|p| p.generation > g);
        if after == 0 || self.report.generations as u32 <= after || !planless(after) {
            return None;
        }
        let plan = greedy_probe(&self.view, self.budgets.local, None)?;
        Some(plan.iter().map(|&a| self.view.cost(a as usize)).sum())
    }
}
