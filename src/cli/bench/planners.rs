//! `plahx bench planners`: PLAHX beside our A* and GBFS and Fast Downward's `lama-first` and
//! `astar(ff())`, on IPC instances and on the paper's four domains (issue 3's evidence).
//!
//! It is a spec run by the sweep engine (`plahx sweep`; `experiments/planners.toml` is the
//! same spec as a file): every planner is a job on a worker of a single-machine cluster
//! (`--workers`, default 1 so runs do not compete for the cores), Fast Downward included
//! (found as `plahx sweep` finds it). "cpu" is the worker's CPU seconds for the job, Fast
//! Downward's whole process tree included; "search" the search alone (Fast Downward: its own
//! "Search time" line). Every plan passed our validator on the worker and the coordinator.
//! Ratios are per domain: the sum of a planner's times over the instances both it and
//! lama-first solved, divided by lama-first's sum.

use super::baselines::shared_dir;
use crate::cli::sweep::results::ResultLine;
use crate::cli::sweep::spec::{GenerateSet, ProblemSet, Spec};
use crate::cli::sweep::{run_spec, Options, SweepError, Target};
use crate::cli::Exit;
use clap::Args;
use serde::Serialize;
use std::path::{Path, PathBuf};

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
    /// Keep the sweep here (results.jsonl: a rerun skips finished jobs; generated instances).
    #[arg(long, value_name = "DIR")]
    work_dir: Option<PathBuf>,
    /// Workers of the single-machine cluster (1: one job at a time, for clean timings).
    #[arg(long, value_name = "N", default_value_t = 1)]
    workers: usize,
    /// Fast Downward's driver [default: as `plahx sweep` finds it].
    #[arg(long, value_name = "PATH")]
    fast_downward: Option<PathBuf>,
}

#[derive(Serialize, Clone, Debug, Default)]
struct Run {
    planner: String,
    status: String,
    length: Option<u64>,
    cpu_s: Option<f64>,
    search_s: Option<f64>,
    expanded: Option<u64>,
    valid: Option<bool>,
    /// PLAHX only: `population`, `fallback` or `polish`.
    source: Option<String>,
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
    /// Σ cpu / Σ our A*'s cpu, and the same for search seconds, over instances both solved
    /// (issue 8's target on the paper's domains: ≤ 3).
    cpu_ratio_to_astar: Option<f64>,
    search_ratio_to_astar: Option<f64>,
    from_population: Option<usize>,
}

/// The spec of these flags: IPC instances as problem sets, paper domains generated.
fn spec(a: &PlannersArgs, shared: &Path) -> Result<Spec, String> {
    let mut problems = Vec::new();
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
            let problem = base.join(format!("{}.pddl", problem.trim_end_matches(".pddl")));
            for f in [&base.join("domain.pddl"), &problem] {
                if !f.is_file() {
                    return Err(format!("instance `{item}`: no file {}", f.display()));
                }
            }
            problems.push(ProblemSet {
                domain: base.join("domain.pddl"),
                problems: problem.display().to_string(),
                group: Some(format!("ipc/{folder}")),
            });
        }
    }
    let generate = if a.paper > 0 {
        ["blocks", "hanoi", "grippers", "rearrangement"]
            .map(|d| GenerateSet {
                domain: d.into(),
                count: a.paper,
                seed: a.seed,
            })
            .into()
    } else {
        Vec::new()
    };
    Ok(Spec {
        title: Some("Planners side by side (bench planners)".into()),
        problems,
        generate,
        planners: PLANNERS.map(String::from).into(),
        seeds: vec![a.seed],
        time_limit: a.timeout,
        heuristic: "ff".into(),
        spread: "never".into(),
        ..Spec::default()
    })
}

fn to_run(l: &ResultLine) -> Run {
    let solved = l.status == "solved";
    Run {
        planner: l.planner.clone(),
        status: if l.status == "error" {
            format!("error: {}", l.reason.as_deref().unwrap_or(""))
        } else {
            l.status.clone()
        },
        length: l.length.map(|x| x as u64),
        cpu_s: if solved { l.cpu_seconds } else { None },
        search_s: if solved { l.search_seconds } else { None },
        expanded: Some(l.expansions),
        valid: solved.then_some(true),
        source: l.source.clone(),
    }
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
    let spec = match spec(&a, &shared) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::InputError;
        }
    };
    let scratch = std::env::temp_dir().join(format!("plahx-planners-{}", std::process::id()));
    let work = a.work_dir.clone().unwrap_or_else(|| scratch.clone());
    let options = Options {
        target: Target {
            cluster: None,
            token_file: None,
            workers: Some(a.workers.max(1)),
            transport: "shm".into(),
            in_flight: Some(a.workers.max(1)),
        },
        fast_downward: a.fast_downward.clone(),
        shard: None,
        retry_failed: false,
        list: false,
        quiet: false,
    };
    let result = run_spec(&spec, Path::new("."), &work, &options);
    let lines = crate::cli::sweep::results::read_all(&work);
    if a.work_dir.is_none() {
        let _ = std::fs::remove_dir_all(&scratch);
    }
    match result {
        Ok(s) if s.interrupted => return Exit::Interrupted,
        Ok(_) => {}
        Err(SweepError::Input(e)) => {
            eprintln!("error: {e}");
            return Exit::InputError;
        }
        Err(SweepError::Run(e)) => {
            eprintln!("error: {e}");
            return Exit::Failure;
        }
    }
    let lines = match lines {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::Failure;
        }
    };
    let mut keys: Vec<(String, String)> = Vec::new();
    for l in &lines {
        let k = (l.group.clone(), l.instance.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let rows: Vec<Row> = keys
        .into_iter()
        .map(|(group, instance)| Row {
            runs: PLANNERS
                .iter()
                .map(|p| {
                    lines
                        .iter()
                        .find(|l| l.group == group && l.instance == instance && l.planner == *p)
                        .map_or_else(
                            || Run {
                                planner: p.to_string(),
                                status: "missing".into(),
                                ..Run::default()
                            },
                            to_run,
                        )
                })
                .collect(),
            group,
            instance,
        })
        .collect();
    if a.json {
        for row in &rows {
            println!("{}", serde_json::to_string(row).expect("rows serialise"));
        }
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
    let groups = super::groups_in_order(rows.iter().map(|r| r.group.as_str()));
    let mut out = Vec::new();
    for g in &groups {
        let mine: Vec<&Row> = rows.iter().filter(|r| &r.group == g).collect();
        for (pi, &p) in PLANNERS.iter().enumerate() {
            let (astar, lama) = (1, 3);
            let solved = mine.iter().filter(|r| r.runs[pi].length.is_some()).count();
            let solved_with = |other: usize| -> Vec<&&Row> {
                mine.iter()
                    .filter(|r| r.runs[pi].length.is_some() && r.runs[other].length.is_some())
                    .collect()
            };
            let both = solved_with(lama);
            let sum = |rs: &[&&Row], i: usize, f: fn(&Run) -> Option<f64>| {
                rs.iter().map(|r| f(&r.runs[i]).unwrap_or(0.0)).sum::<f64>()
            };
            let ratio_to = |other: usize, f: fn(&Run) -> Option<f64>| {
                let rows = solved_with(other);
                let l = sum(&rows, other, f);
                (l > 0.0).then(|| sum(&rows, pi, f) / l)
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
                cpu_ratio_to_lama: ratio_to(lama, |r| r.cpu_s),
                search_ratio_to_lama: ratio_to(lama, |r| r.search_s),
                cpu_ratio_to_astar: ratio_to(astar, |r| r.cpu_s),
                search_ratio_to_astar: ratio_to(astar, |r| r.search_s),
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
        "{:<18} {:<14} {:>7} {:>9} {:>12} {:>10} {:>12} {:>10} {:>13} {:>14}",
        "group",
        "planner",
        "solved",
        "≤ lama",
        "CPU s",
        "CPU/lama",
        "search/lama",
        "CPU/astar",
        "search/astar",
        "from population"
    );
    let cell = |x: Option<f64>| x.map_or("-".into(), |x| format!("{x:.2}"));
    for s in summaries {
        println!(
            "{:<18} {:<14} {:>7} {:>9} {:>12.3} {:>10} {:>12} {:>10} {:>13} {:>14}",
            s.group,
            s.planner,
            format!("{}/{}", s.solved, s.instances),
            format!("{}/{}", s.not_longer_than_lama, s.both_solved_with_lama),
            s.cpu_s,
            cell(s.cpu_ratio_to_lama),
            cell(s.search_ratio_to_lama),
            cell(s.cpu_ratio_to_astar),
            cell(s.search_ratio_to_astar),
            s.from_population.map_or(String::new(), |n| n.to_string())
        );
    }
}
