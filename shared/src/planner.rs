//! One entry point for every planner configuration: ground, search, validate, report.
//!
//! Whatever searched, a plan leaves [`solve`] only after the lifted validator
//! ([`crate::validate`]) accepted it; a rejected plan is a bug and is reported as
//! [`Status::InternalError`], never printed as a solution.

use crate::ground::{ground, GroundTask};
use crate::heuristic::HeuristicKind;
use crate::pddl::LiftedTask;
use crate::plahx::{self, PlahxConfig, PlahxReport, RunLimits, StopReason};
use crate::search::{self, LimitKind, Outcome, SearchOptions, SearchStats, SearchTask};
use crate::validate::{validate_names, Verdict};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The search algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    #[default]
    Astar,
    Gbfs,
}

impl std::str::FromStr for Algorithm {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "astar" => Ok(Algorithm::Astar),
            "gbfs" => Ok(Algorithm::Gbfs),
            _ => Err(format!("unknown search `{s}` (expected astar or gbfs)")),
        }
    }
}

/// How a planning run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Solved,
    Unsolvable,
    /// An incomplete configuration (restricted actions, or a pruning bound) found nothing.
    NoPlan,
    Limit,
    Cancelled,
    InternalError,
}

/// The result of [`solve`], with the fields `plahx plan --json` prints.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PlanReport {
    pub status: Status,
    /// Ground action names of the plan, such as `(pick-up a)`.
    pub plan: Vec<String>,
    pub length: usize,
    pub cost: u64,
    pub limit: Option<LimitKind>,
    pub expanded: u64,
    pub generated: u64,
    pub evaluated: u64,
    pub ground_actions: usize,
    pub ground_facts: usize,
    pub grounding_seconds: f64,
    pub search_seconds: f64,
    pub total_seconds: f64,
    /// Why the task is unsolvable, or what went wrong.
    pub reason: Option<String>,
    pub search: SearchStats,
    /// The population search's metrics (`--planner plahx` only).
    pub plahx: Option<PlahxReport>,
}

impl PlanReport {
    fn empty(task: &GroundTask) -> PlanReport {
        PlanReport {
            status: Status::NoPlan,
            plan: Vec::new(),
            length: 0,
            cost: 0,
            limit: None,
            expanded: 0,
            generated: 0,
            evaluated: 0,
            ground_actions: task.stats.actions,
            ground_facts: task.stats.facts,
            grounding_seconds: task.stats.seconds,
            search_seconds: 0.0,
            total_seconds: 0.0,
            reason: None,
            search: SearchStats::default(),
            plahx: None,
        }
    }
}

/// Runs the PLAHX population search and validates its plan on the lifted task.
pub fn plahx_and_validate(
    lifted: &LiftedTask,
    task: &GroundTask,
    config: &PlahxConfig,
    limits: &RunLimits,
    started: Instant,
) -> Result<PlanReport, plahx::PlahxError> {
    let mut report = PlanReport::empty(task);
    let mut r = plahx::run(task, config, limits)?;
    report.expanded = r.expansions + r.fallback_expansions + r.polish_expansions;
    report.generated = r.generated;
    report.evaluated = r.evaluated;
    report.search_seconds = r.seconds;
    if let Some(plan) = &r.plan {
        let names: Vec<String> = plan
            .iter()
            .map(|&a| task.actions[a as usize].name.clone())
            .collect();
        accept_plan(lifted, names, &mut report);
    } else if r.proved_unsolvable {
        report.status = Status::Unsolvable;
        report.reason = Some(
            task.unsolvable
                .clone()
                .unwrap_or_else(|| "the fallback search exhausted the state space".into()),
        );
    } else {
        report.status = match r.stop_reason {
            StopReason::TimeLimit => {
                report.limit = Some(LimitKind::Time);
                Status::Limit
            }
            StopReason::Cancelled => Status::Cancelled,
            _ => Status::NoPlan,
        };
    }
    // Plans are reported by name above; the indices only repeat them.
    r.plan = None;
    r.archive.iter_mut().for_each(|a| a.plan.clear());
    report.plahx = Some(r);
    report.total_seconds = started.elapsed().as_secs_f64();
    Ok(report)
}

/// Runs one search configuration on a ground task and validates the plan on the lifted task.
pub fn search_and_validate(
    lifted: &LiftedTask,
    task: &GroundTask,
    algorithm: Algorithm,
    heuristic: HeuristicKind,
    options: &SearchOptions,
    started: Instant,
) -> PlanReport {
    let mut report = PlanReport::empty(task);
    if let Some(why) = &task.unsolvable {
        report.status = Status::Unsolvable;
        report.reason = Some(why.clone());
        report.total_seconds = started.elapsed().as_secs_f64();
        return report;
    }
    let view = SearchTask::new(task);
    let mut h = heuristic.build(&view);
    let result = match algorithm {
        Algorithm::Astar => search::astar(&view, h.as_mut(), options),
        Algorithm::Gbfs => search::gbfs(&view, h.as_mut(), options),
    };
    report.expanded = result.stats.expanded;
    report.generated = result.stats.generated;
    report.evaluated = result.stats.evaluated;
    report.search_seconds = result.stats.seconds;
    match &result.outcome {
        Outcome::Solved { plan, .. } => {
            let names: Vec<String> = plan
                .iter()
                .map(|&a| task.actions[a as usize].name.clone())
                .collect();
            accept_plan(lifted, names, &mut report);
        }
        Outcome::Exhausted => {
            report.status = Status::Unsolvable;
            report.reason = Some("the search space is exhausted".into());
        }
        Outcome::BoundExhausted => report.status = Status::NoPlan,
        Outcome::Limit(k) => {
            report.status = Status::Limit;
            report.limit = Some(*k);
        }
        Outcome::Cancelled => report.status = Status::Cancelled,
    }
    report.search = result.stats;
    report.total_seconds = started.elapsed().as_secs_f64();
    report
}

/// Validates `names` on the lifted task; on success records the plan as the solution.
pub fn accept_plan(lifted: &LiftedTask, names: Vec<String>, report: &mut PlanReport) {
    match validate_names(lifted, &names) {
        Ok(Verdict::Valid { length, cost }) => {
            report.status = Status::Solved;
            report.length = length;
            report.cost = cost;
            report.plan = names;
        }
        Ok(v) => {
            report.status = Status::InternalError;
            report.reason = Some(format!(
                "the search returned a plan the validator rejects: {v}"
            ));
        }
        Err(d) => {
            report.status = Status::InternalError;
            report.reason = Some(format!(
                "the search returned an unreadable plan: {}",
                d.message
            ));
        }
    }
}

/// Grounds and solves in one call.
///
/// ```
/// use plahx_core::{pddl::{parse_task, SourceFile}, planner::{solve, Algorithm, Status}};
/// use plahx_core::{heuristic::HeuristicKind, search::SearchOptions};
/// let d = SourceFile::new("d", "(define (domain d) (:predicates (p) (q)) \
///     (:action a :parameters () :precondition (p) :effect (q)))");
/// let p = SourceFile::new("p", "(define (problem p) (:domain d) (:init (p)) (:goal (q)))");
/// let lifted = parse_task(&d, &p).unwrap().0;
/// let r = solve(&lifted, Algorithm::Astar, HeuristicKind::Ff, &SearchOptions::default());
/// assert_eq!(r.status, Status::Solved);
/// assert_eq!(r.plan, vec!["(a)"]);
/// ```
pub fn solve(
    lifted: &LiftedTask,
    algorithm: Algorithm,
    heuristic: HeuristicKind,
    options: &SearchOptions,
) -> PlanReport {
    let started = Instant::now();
    let task = ground(lifted);
    search_and_validate(lifted, &task, algorithm, heuristic, options, started)
}
