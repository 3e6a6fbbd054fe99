//! `plahx bench planners`: PLAHX beside our A* and GBFS and Fast Downward's `lama-first` and
//! `astar(ff())`, on IPC instances and on the paper's four domains (issue 3's evidence).
//!
//! Our planners run in this process, one at a time, each timed by this thread's CPU clock from
//! parsing to the validated plan ("cpu"), and separately for the search alone ("search"). Fast
//! Downward runs through `../shared/tools/run-baselines`: "cpu" is its whole process tree
//! (driver, translator, search), "search" its own "Search time" line. Ratios are per domain:
//! the sum of a planner's times over the instances both it and lama-first solved, divided by
//! lama-first's sum.

use super::baselines::{run_baseline, shared_dir, thread_cpu_seconds};
use crate::cli::Exit;
use clap::Args;
use plahx_core::ground::ground;
use plahx_core::heuristic::HeuristicKind;
use plahx_core::pddl::load_task;
use plahx_core::plahx::{PlahxConfig, PlanSource, RunLimits};
use plahx_core::planner::{plahx_and_validate, search_and_validate, Algorithm, PlanReport, Status};
use plahx_core::search::{Limits, SearchOptions};
use plahx_domains::generate::{generate, write_benchmark, GenerateOptions};
use plahx_domains::Domain;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const DEFAULT_IPC: &str = "blocks/probBLOCKS-4-0,blocks/probBLOCKS-5-0,blocks/probBLOCKS-6-0,blocks/probBLOCKS-7-0,\
blocks/probBLOCKS-8-0,blocks/probBLOCKS-9-0,gripper/prob01,gripper/prob02,gripper/prob03,gripper/prob04,\
logistics00/probLOGISTICS-4-0,logistics00/probLOGISTICS-5-0,logistics00/probLOGISTICS-6-0,\
logistics00/probLOGISTICS-7-0,hanoi/pfile3,hanoi/pfile4,hanoi/pfile5,hanoi/pfile6";

const PLANNERS: [&str; 5] = ["plahx", "astar", "gbfs", "fd-lama-first", "fd-astar-ff"];

#[derive(Args, Debug)]
pub struct PlannersArgs {
    /// The reference material (benchmarks/ and tools/); default as for `bench compare`.
    #[arg(long, value_name = "DIR")]
    shared: Option<PathBuf>,
    /// IPC instances as FOLDER/PROBLEM (under benchmarks/ipc/downward-benchmarks, or
    /// `hanoi/…` under benchmarks/ipc/classical-domains/classical), comma-separated; `none`
    /// for none.
    #[arg(long, value_name = "SET", default_value = DEFAULT_IPC)]
    ipc: String,
    /// Instances per paper domain, generated with `--seed` (0 for none).
    #[arg(long, value_name = "N", default_value_t = 10)]
    paper: usize,
    /// Seed of the generated instances and of PLAHX.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Time limit per run in seconds (ours: wall-clock; Fast Downward: CPU).
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    timeout: f64,
    /// One JSON object per instance, then one per domain summary.
    #[arg(long)]
    json: bool,
    /// Keep the generated instances and Fast Downward's work here.
    #[arg(long, value_name = "DIR")]
    work_dir: Option<PathBuf>,
    /// PLAHX's configuration (TOML, as for `plan --config`); `--seed` still sets its seed.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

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

#[derive(Serialize, Debug)]
struct Row {
    group: String,
    instance: String,
    runs: Vec<Run>,
}

#[derive(Serialize, Debug)]
struct Summary {
    group: String,
    planner: String,
    instances: usize,
    solved: usize,
    /// Instances where the plan is no longer than lama-first's (both solved).
    not_longer_than_lama: usize,
    both_solved_with_lama: usize,
    cpu_s: f64,
    /// Σ cpu / Σ lama-first cpu over instances both solved.
    cpu_ratio_to_lama: Option<f64>,
    search_ratio_to_lama: Option<f64>,
    from_population: Option<usize>,
}

fn instances(a: &PlannersArgs, shared: &Path, work: &Path) -> Result<Vec<Instance>, String> {
    let mut out = Vec::new();
    if a.ipc != "none" {
        let fd_bench = shared.join("benchmarks/ipc/downward-benchmarks");
        let classical = shared.join("benchmarks/ipc/classical-domains/classical");
        for item in a.ipc.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (folder, problem) = item
                .rsplit_once('/')
                .ok_or_else(|| format!("instance `{item}`: expected FOLDER/PROBLEM"))?;
            let base = if fd_bench.join(folder).is_dir() {
                fd_bench.join(folder)
            } else {
                classical.join(folder)
            };
            let inst = Instance {
                group: format!("ipc/{folder}"),
                name: item.to_string(),
                domain: base.join("domain.pddl"),
                problem: base.join(format!("{}.pddl", problem.trim_end_matches(".pddl"))),
            };
            for f in [&inst.domain, &inst.problem] {
                if !f.is_file() {
                    return Err(format!("instance `{item}`: no file {}", f.display()));
                }
            }
            out.push(inst);
        }
    }
    if a.paper > 0 {
        for domain in [
            Domain::Blocks,
            Domain::Hanoi,
            Domain::Grippers,
            Domain::Rearrangement,
        ] {
            let opts = GenerateOptions {
                domain,
                count: a.paper,
                seed: a.seed,
            };
            let generated = generate(&opts, &|_| {})?;
            let dir = work.join("paper").join(domain.name());
            write_benchmark(&dir, domain, &generated)
                .map_err(|e| format!("cannot write {}: {e}", dir.display()))?;
            let index =
                std::fs::read_to_string(dir.join("index.jsonl")).map_err(|e| e.to_string())?;
            for line in index.lines() {
                let v: serde_json::Value = serde_json::from_str(line).map_err(|e| e.to_string())?;
                out.push(Instance {
                    group: format!("paper/{}", domain.name()),
                    name: v["id"].as_str().unwrap_or("?").to_string(),
                    domain: dir.join("domain.pddl"),
                    problem: dir.join(v["problem"].as_str().unwrap_or("")),
                });
            }
        }
    }
    Ok(out)
}

fn ours(planner: &str, inst: &Instance, a: &PlannersArgs, config: &PlahxConfig) -> Run {
    run_ours(planner, inst, a.timeout, config)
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

pub(super) fn fd(planner: &str, inst: &Instance, shared: &Path, work: &Path, timeout: f64) -> Run {
    let mut run = Run {
        planner: planner.into(),
        ..Run::default()
    };
    let dir = work
        .join("fd")
        .join(inst.group.replace('/', "_"))
        .join(inst.name.replace('/', "_"));
    match run_baseline(shared, planner, &inst.domain, &inst.problem, &dir, timeout) {
        Ok(v) => {
            run.status = v["status"].as_str().unwrap_or("?").to_string();
            run.expanded = v["expanded"].as_u64();
            run.valid = v["valid"].as_bool();
            if run.status == "solved" {
                run.length = v["plan_length"].as_u64();
                run.cpu_s = v["cpu_s"].as_f64();
                run.search_s = v["search_time_s"].as_f64();
            }
        }
        Err(e) => run.status = format!("error: {e}"),
    }
    run
}

pub fn run(a: PlannersArgs) -> Exit {
    let shared = match shared_dir(&a.shared) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::InputError;
        }
    };
    if cfg!(debug_assertions) {
        eprintln!("warning: this is a debug build; build with --release for meaningful timings");
    }
    let work = a.work_dir.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("plahx-planners-{}", std::process::id()))
    });
    let config = match bench_config(a.config.as_deref(), false, a.seed) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::InputError;
        }
    };
    let insts = match instances(&a, &shared, &work) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::InputError;
        }
    };
    let mut rows = Vec::new();
    for (k, inst) in insts.iter().enumerate() {
        eprintln!("[{}/{}] {} {}", k + 1, insts.len(), inst.group, inst.name);
        let runs: Vec<Run> = PLANNERS
            .iter()
            .map(|&p| {
                if p.starts_with("fd-") {
                    fd(p, inst, &shared, &work, a.timeout)
                } else {
                    ours(p, inst, &a, &config)
                }
            })
            .collect();
        let row = Row {
            group: inst.group.clone(),
            instance: inst.name.clone(),
            runs,
        };
        if a.json {
            println!("{}", serde_json::to_string(&row).expect("rows serialise"));
        }
        rows.push(row);
    }
    if a.work_dir.is_none() {
        let _ = std::fs::remove_dir_all(&work);
    }
    let summaries = summarise(&rows);
    if a.json {
        for s in &summaries {
            println!("{}", serde_json::to_string(s).expect("summaries serialise"));
        }
    } else {
        print_tables(&rows, &summaries);
    }
    Exit::Success
}

fn summarise(rows: &[Row]) -> Vec<Summary> {
    let mut groups: Vec<String> = rows.iter().map(|r| r.group.clone()).collect();
    groups.dedup();
    let mut out = Vec::new();
    for g in &groups {
        let mine: Vec<&Row> = rows.iter().filter(|r| &r.group == g).collect();
        for (pi, &p) in PLANNERS.iter().enumerate() {
            let lama = 3;
            let solved = mine.iter().filter(|r| r.runs[pi].length.is_some()).count();
            let both: Vec<&&Row> = mine
                .iter()
                .filter(|r| r.runs[pi].length.is_some() && r.runs[lama].length.is_some())
                .collect();
            let sum = |rs: &[&&Row], i: usize, f: fn(&Run) -> Option<f64>| {
                rs.iter().map(|r| f(&r.runs[i]).unwrap_or(0.0)).sum::<f64>()
            };
            let ratio = |f: fn(&Run) -> Option<f64>| {
                let l = sum(&both, lama, f);
                (l > 0.0).then(|| sum(&both, pi, f) / l)
            };
            out.push(Summary {
                group: g.clone(),
                planner: p.into(),
                instances: mine.len(),
                solved,
                not_longer_than_lama: both
                    .iter()
                    .filter(|r| r.runs[pi].length <= r.runs[lama].length)
                    .count(),
                both_solved_with_lama: both.len(),
                cpu_s: mine.iter().map(|r| r.runs[pi].cpu_s.unwrap_or(0.0)).sum(),
                cpu_ratio_to_lama: ratio(|r| r.cpu_s),
                search_ratio_to_lama: ratio(|r| r.search_s),
                from_population: (p == "plahx").then(|| {
                    mine.iter()
                        .filter(|r| r.runs[pi].source.as_deref() == Some("population"))
                        .count()
                }),
            });
        }
    }
    out
}

fn print_tables(rows: &[Row], summaries: &[Summary]) {
    let cell = |r: &Run| match (r.length, r.cpu_s) {
        (Some(l), Some(c)) => format!("{l} {c:.3}s"),
        _ => r.status.chars().take(12).collect(),
    };
    println!(
        "{:<18} {:<34} {:>14} {:>14} {:>14} {:>14} {:>14}",
        "group", "instance", "plahx", "astar", "gbfs", "fd-lama-first", "fd-astar-ff"
    );
    for r in rows {
        print!("{:<18} {:<34}", r.group, r.instance);
        for run in &r.runs {
            print!(" {:>14}", cell(run));
        }
        println!();
    }
    println!("\n(cells: plan length and CPU seconds from parsing to validated plan; FD: its process tree)\n");
    println!(
        "{:<18} {:<14} {:>7} {:>9} {:>12} {:>10} {:>12} {:>14}",
        "group",
        "planner",
        "solved",
        "≤ lama",
        "CPU s",
        "CPU/lama",
        "search/lama",
        "from population"
    );
    for s in summaries {
        println!(
            "{:<18} {:<14} {:>7} {:>9} {:>12.3} {:>10} {:>12} {:>14}",
            s.group,
            s.planner,
            format!("{}/{}", s.solved, s.instances),
            format!("{}/{}", s.not_longer_than_lama, s.both_solved_with_lama),
            s.cpu_s,
            s.cpu_ratio_to_lama
                .map_or("-".into(), |x| format!("{x:.2}")),
            s.search_ratio_to_lama
                .map_or("-".into(), |x| format!("{x:.2}")),
            s.from_population.map_or(String::new(), |n| n.to_string())
        );
    }
}
