//! The runs behind `plahx bench scale`: one instance, one planner, in this process (ours,
//! timed by this thread's CPU clock from parsing to the validated plan) or Fast Downward
//! (its plan checked by our validator).
//!
//! Kept apart from the sweep engine (`plahx sweep`) because the scale bench needs per-run
//! details the sweep's results do not carry yet (time to the first plan, LM-cut's bound);
//! moving it onto the engine is the follow-up.

use super::baselines::{run_fd, thread_cpu_seconds, FastDownward};
use plahx_core::ground::ground;
use plahx_core::heuristic::HeuristicKind;
use plahx_core::pddl::load_task;
use plahx_core::plahx::{PlahxConfig, PlanSource, RunLimits};
use plahx_core::planner::{plahx_and_validate, search_and_validate, Algorithm, PlanReport, Status};
use plahx_core::search::{Limits, SearchOptions};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The PLAHX configuration of a benchmark: `file` (over the paper's configuration when
/// `paper`), else the default or the paper's, with `seed`.
pub(super) fn bench_config(
    file: Option<&Path>,
    paper: bool,
    seed: u64,
) -> Result<PlahxConfig, String> {
    let base = paper.then(PlahxConfig::paper);
    let config = match file {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            PlahxConfig::from_toml_over(&text, base)
                .map_err(|e| format!("{}: {e}", path.display()))?
        }
        None => base.unwrap_or_default(),
    };
    Ok(PlahxConfig { seed, ..config })
}

pub(super) struct Instance {
    pub group: String,
    pub name: String,
    pub domain: PathBuf,
    pub problem: PathBuf,
}

#[derive(Serialize, Clone, Debug, Default)]
pub(super) struct Run {
    pub planner: String,
    pub status: String,
    pub length: Option<u64>,
    pub cpu_s: Option<f64>,
    pub search_s: Option<f64>,
    pub expanded: Option<u64>,
    pub valid: Option<bool>,
    /// PLAHX only: `population`, `fallback` or `polish`.
    pub source: Option<String>,
    /// PLAHX only: seconds from the run's start to its first archived plan.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_plan_s: Option<f64>,
    /// PLAHX only: LM-cut(s_I), a lower bound on every plan's cost.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower_bound: Option<u32>,
}

/// Runs one of our planners (`plahx` with `config`, `astar` or `gbfs` with hFF) on `inst`,
/// timing it by this thread's CPU clock from parsing to the validated plan.
pub(super) fn run_ours(planner: &str, inst: &Instance, timeout: f64, config: &PlahxConfig) -> Run {
    let mut run = Run {
        planner: planner.into(),
        ..Run::default()
    };
    let cpu0 = thread_cpu_seconds();
    let started = Instant::now();
    let lifted = match load_task(&inst.domain, &inst.problem) {
        Ok((t, _)) => t,
        Err(d) => {
            run.status = format!("input error: {}", d.message);
            return run;
        }
    };
    let task = ground(&lifted);
    let search0 = thread_cpu_seconds();
    let time = Some(Duration::from_secs_f64(timeout));
    let report: PlanReport = if planner == "plahx" {
        match plahx_and_validate(
            &lifted,
            &task,
            config,
            &RunLimits { time, cancel: None },
            started,
        ) {
            Ok(r) => r,
            Err(e) => {
                run.status = format!("error: {e}");
                return run;
            }
        }
    } else {
        let algorithm = if planner == "gbfs" {
            Algorithm::Gbfs
        } else {
            Algorithm::Astar
        };
        let options = SearchOptions {
            limits: Limits {
                time,
                ..Limits::default()
            },
            preferred_operators: algorithm == Algorithm::Gbfs,
            ..SearchOptions::default()
        };
        search_and_validate(
            &lifted,
            &task,
            algorithm,
            HeuristicKind::Ff,
            &options,
            started,
        )
    };
    let end = thread_cpu_seconds();
    run.status = format!("{:?}", report.status).to_lowercase();
    run.expanded = Some(report.expanded);
    if report.status == Status::Solved {
        run.length = Some(report.length as u64);
        run.valid = Some(true);
        run.cpu_s = Some(end - cpu0);
        run.search_s = Some(end - search0);
    }
    if let Some(p) = &report.plahx {
        run.first_plan_s = p.archive.iter().map(|a| a.seconds).reduce(f64::min);
        run.lower_bound = p.lower_bound;
    }
    run.source = report
        .plahx
        .as_ref()
        .and_then(|p| p.source.as_ref())
        .map(|s| match s {
            PlanSource::Population { .. } => "population".to_string(),
            PlanSource::Fallback => "fallback".to_string(),
            PlanSource::Polish => "polish".to_string(),
        });
    run
}

pub(super) fn fd(planner: &str, inst: &Instance, fd: &FastDownward, timeout: f64) -> Run {
    let r = run_fd(fd, planner, &inst.domain, &inst.problem, timeout);
    let solved = r.status == "solved";
    Run {
        planner: planner.into(),
        status: match r.error {
            Some(e) if !solved => format!("{}: {e}", r.status),
            _ => r.status,
        },
        expanded: r.expanded,
        valid: r.valid,
        length: r.length,
        cpu_s: r.cpu_s.filter(|_| solved),
        search_s: r.search_s.filter(|_| solved),
        ..Run::default()
    }
}
