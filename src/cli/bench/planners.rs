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

use super::baselines::{ipc_problem_sets, rows, run_bench_spec, Row, Run};
use crate::cli::sweep::spec::{GenerateSet, Spec};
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
    let problems = if a.ipc == "none" {
        Vec::new()
    } else {
        ipc_problem_sets(&a.ipc, shared, "ipc/")?
    };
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

pub fn run(a: PlannersArgs) -> Exit {
    super::exit_of(measure_all(&a))
}

fn measure_all(a: &PlannersArgs) -> Result<Exit, Exit> {
    let shared = super::timing_shared_dir(&a.shared)?;
    let spec = super::input(spec(a, &shared))?;
    let lines = run_bench_spec(
        &spec,
        a.work_dir.as_deref(),
        a.workers,
        a.fast_downward.clone(),
    )?;
    let mut keys: Vec<(String, String)> = Vec::new();
    for l in &lines {
        let k = (l.group.clone(), l.instance.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let rows = rows(keys, &PLANNERS, &lines, a.json);
    let summaries = summarise(&rows);
    if a.json {
        for s in &summaries {
            println!("{}", serde_json::to_string(s).expect("summaries serialise"));
        }
    } else {
        print_tables(&rows, &summaries);
    }
    Ok(Exit::Success)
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
