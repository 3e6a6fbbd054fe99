//! `plahx bench compare`: our A* + hFF against Fast Downward's `astar(ff())`, side by side on
//! the same instances.
//!
//! Our side runs in this process: the task is parsed and grounded once (not timed), then each
//! repetition builds the hFF evaluator and runs A* on the full ground task, timed with the CPU
//! clock of this thread (the search is single-threaded). Building the heuristic is counted,
//! which Fast Downward's "Search time" does not count; the comparison errs against us. Fast
//! Downward (found as the workers find it: `--fast-downward`, `$FAST_DOWNWARD`, the
//! `up-fast-downward` package) runs `astar(ff())`; its `search_time_s` is FD's own "Search
//! time" line (translation and preprocessing excluded), and its `cpu_s` (driver, translator and
//! search) is shown too; our validator checks its plan. Each side runs `--repeat` times,
//! interleaved, and the medians are reported: FD's search on these instances takes
//! milliseconds, where one noisy run can double a ratio.
//!
//! The target (issue 2): on every instance our search at least 1.5× faster than FD's, with a
//! plan no longer than FD's.

use super::baselines::{fast_downward, median, run_fd, thread_cpu_seconds};
use crate::cli::Exit;
use clap::Args;
use plahx_core::ground::{ground, GroundTask};
use plahx_core::heuristic::HeuristicKind;
use plahx_core::pddl::{load_task, LiftedTask};
use plahx_core::search::{self, Limits, Outcome, SearchOptions, SearchTask};
use plahx_core::validate::validate_names;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The instances, as `FOLDER/PROBLEM` under `benchmarks/ipc/downward-benchmarks`.
const DEFAULT_INSTANCES: &[&str] = &[
    "blocks/probBLOCKS-8-0",
    "blocks/probBLOCKS-9-0",
    "blocks/probBLOCKS-10-0",
    "gripper/prob02",
    "gripper/prob03",
    "logistics00/probLOGISTICS-6-0",
    "logistics00/probLOGISTICS-7-0",
];

/// Speed-up of our search over Fast Downward's that the issue asks for.
const TARGET_RATIO: f64 = 1.5;

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The benchmark instances (a directory with `benchmarks/`). Default: `$PLAHX_SHARED`, else
    /// `../shared` from the current directory, else `../shared` beside this binary's repository.
    #[arg(long, value_name = "DIR")]
    shared: Option<PathBuf>,
    /// Fast Downward's driver (fast-downward.py or an executable) [default: $FAST_DOWNWARD,
    /// else the up-fast-downward Python package].
    #[arg(long, value_name = "PATH")]
    fast_downward: Option<PathBuf>,
    /// `default` (IPC blocks probBLOCKS-8-0, 9-0, 10-0; gripper prob02, prob03; logistics00
    /// probLOGISTICS-6-0, 7-0), or a comma-separated list of `FOLDER/PROBLEM` (under
    /// `benchmarks/ipc/downward-benchmarks`, with `FOLDER/domain.pddl`) or `DOMAIN:PROBLEM` paths.
    #[arg(long, value_name = "SET", default_value = "default")]
    instances: String,
    /// Runs of each planner per instance; the medians are reported.
    #[arg(long, value_name = "N", default_value_t = 3,
          value_parser = clap::value_parser!(u32).range(1..))]
    repeat: u32,
    /// Time limit of each run in seconds (our search time; Fast Downward's CPU time).
    #[arg(long, value_name = "S", default_value_t = 300.0)]
    timeout: f64,
    /// One JSON object per instance on standard output instead of the table.
    #[arg(long)]
    json: bool,
}

/// One instance to compare.
struct Instance {
    name: String,
    domain: PathBuf,
    problem: PathBuf,
}

/// Our side of one instance.
#[derive(Serialize, Debug, Default)]
struct Ours {
    status: String,
    length: Option<usize>,
    expanded: Option<u64>,
    generated: Option<u64>,
    /// Whether our lifted validator accepted the plan.
    valid: Option<bool>,
    /// Median CPU seconds of heuristic construction + A*.
    search_cpu_s: Option<f64>,
    search_cpu_s_runs: Vec<f64>,
    ground_actions: usize,
    ground_facts: usize,
}

/// Fast Downward's side of one instance.
#[derive(Serialize, Debug, Default)]
struct Fd {
    status: String,
    length: Option<u64>,
    expanded: Option<u64>,
    /// Whether our validator accepted FD's plan.
    valid: Option<bool>,
    /// Median of FD's "Search time".
    search_time_s: Option<f64>,
    search_time_s_runs: Vec<f64>,
    /// Median CPU seconds of the whole FD process tree (driver, translator, search).
    cpu_s: Option<f64>,
    error: Option<String>,
}

#[derive(Serialize, Debug)]
struct Row {
    instance: String,
    domain: String,
    problem: String,
    ours: Ours,
    fd: Fd,
    /// FD search seconds / our search CPU seconds (medians).
    ratio: Option<f64>,
    /// Ratio ≥ 1.5 and our plan no longer than FD's.
    target_met: bool,
}

fn instances(spec: &str, shared: &Path) -> Result<Vec<Instance>, String> {
    let ipc = shared.join("benchmarks/ipc/downward-benchmarks");
    let items: Vec<&str> = if spec == "default" {
        DEFAULT_INSTANCES.to_vec()
    } else {
        spec.split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .collect()
    };
    let mut out = Vec::new();
    for item in items {
        let inst = match item.split_once(':') {
            Some((d, p)) => Instance {
                name: Path::new(p)
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| p.to_string()),
                domain: PathBuf::from(d),
                problem: PathBuf::from(p),
            },
            None => {
                let Some((folder, problem)) = item.rsplit_once('/') else {
                    return Err(format!(
                        "instance `{item}`: expected FOLDER/PROBLEM or DOMAIN:PROBLEM"
                    ));
                };
                let problem = problem.trim_end_matches(".pddl");
                Instance {
                    name: format!("{folder}/{problem}"),
                    domain: ipc.join(folder).join("domain.pddl"),
                    problem: ipc.join(folder).join(format!("{problem}.pddl")),
                }
            }
        };
        for f in [&inst.domain, &inst.problem] {
            if !f.is_file() {
                return Err(format!("instance `{item}`: no file {}", f.display()));
            }
        }
        out.push(inst);
    }
    Ok(out)
}

/// Parses and grounds once (not timed); `Err` is the status to report.
fn prepare(inst: &Instance) -> Result<(LiftedTask, GroundTask), String> {
    let lifted = load_task(&inst.domain, &inst.problem)
        .map_err(|d| format!("input error: {}", d.message))?
        .0;
    let task = ground(&lifted);
    Ok((lifted, task))
}

/// One timed search: hFF construction and A* on the full ground task.
fn search_once(lifted: &LiftedTask, task: &GroundTask, timeout: f64, ours: &mut Ours) {
    ours.ground_actions = task.stats.actions;
    ours.ground_facts = task.stats.facts;
    if let Some(why) = &task.unsolvable {
        ours.status = format!("unsolvable: {why}");
        return;
    }
    let options = SearchOptions {
        limits: Limits {
            time: Some(Duration::from_secs_f64(timeout)),
            ..Limits::default()
        },
        ..SearchOptions::default()
    };
    let view = SearchTask::new(task);
    let start = thread_cpu_seconds();
    let mut h = HeuristicKind::Ff.build(&view);
    let result = search::astar(&view, h.as_mut(), &options);
    let cpu = thread_cpu_seconds() - start;
    ours.expanded = Some(result.stats.expanded);
    ours.generated = Some(result.stats.generated);
    ours.status = match &result.outcome {
        Outcome::Solved { plan, .. } => {
            ours.search_cpu_s_runs.push(cpu);
            let names: Vec<String> = plan
                .iter()
                .map(|&a| task.actions[a as usize].name.clone())
                .collect();
            ours.length = Some(names.len());
            ours.valid = Some(
                validate_names(lifted, &names)
                    .map(|v| v.is_valid())
                    .unwrap_or(false),
            );
            "solved".into()
        }
        Outcome::Limit(k) => format!("limit ({k:?})").to_lowercase(),
        Outcome::Exhausted => "unsolvable".into(),
        other => format!("{other:?}").to_lowercase(),
    };
}

fn fmt_opt<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map(|x| x.to_string()).unwrap_or_else(|| "-".into())
}

fn fmt_secs(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.4}")).unwrap_or_else(|| "-".into())
}

pub fn run(a: CompareArgs) -> Exit {
    super::exit_of(measure_all(&a))
}

fn measure_all(a: &CompareArgs) -> Result<Exit, Exit> {
    let shared = super::timing_shared_dir(&a.shared)?;
    let fd_driver = super::input(fast_downward(&a.fast_downward))?;
    let insts = super::input(instances(&a.instances, &shared))?;
    let mut rows = Vec::new();
    let mut failed = false;
    for inst in &insts {
        eprintln!(
            "{}: {} run(s) of our A* + hFF and of FD astar(ff()) …",
            inst.name, a.repeat
        );
        // Interleaved: both sides see the same machine load.
        let mut ours = Ours::default();
        let mut fd = Fd::default();
        let mut fd_cpu = Vec::new();
        let prepared = prepare(inst);
        for _ in 0..a.repeat {
            match &prepared {
                Ok((lifted, task)) => search_once(lifted, task, a.timeout, &mut ours),
                Err(e) => ours.status = e.clone(),
            }
            let run = run_fd(
                &fd_driver,
                "fd-astar-ff",
                &inst.domain,
                &inst.problem,
                a.timeout,
            );
            fd.status = run.status;
            fd.length = run.length;
            fd.expanded = run.expanded;
            fd.valid = run.valid;
            fd.error = run.error;
            if fd.status == "solved" {
                fd.search_time_s_runs.extend(run.search_s);
                fd_cpu.extend(run.cpu_s);
            }
            if ours.status != "solved" || fd.status != "solved" {
                break;
            }
        }
        ours.search_cpu_s = median(&ours.search_cpu_s_runs);
        fd.search_time_s = median(&fd.search_time_s_runs);
        fd.cpu_s = median(&fd_cpu);
        if fd.status == "error" {
            failed = true;
            eprintln!(
                "error: {}: Fast Downward failed: {}",
                inst.name,
                fd.error.as_deref().unwrap_or("")
            );
        }
        let ratio = match (fd.search_time_s, ours.search_cpu_s) {
            (Some(f), Some(o)) if o > 0.0 => Some(f / o),
            _ => None,
        };
        let target_met = ratio.is_some_and(|r| r >= TARGET_RATIO)
            && ours.valid == Some(true)
            && matches!((ours.length, fd.length), (Some(o), Some(f)) if o as u64 <= f);
        let row = Row {
            instance: inst.name.clone(),
            domain: inst.domain.display().to_string(),
            problem: inst.problem.display().to_string(),
            ours,
            fd,
            ratio,
            target_met,
        };
        if a.json {
            println!("{}", serde_json::to_string(&row).expect("rows serialise"));
        }
        rows.push(row);
    }
    if !a.json {
        print_table(&rows, a.repeat);
    }
    Ok(if failed { Exit::Failure } else { Exit::Success })
}

fn print_table(rows: &[Row], repeat: u32) {
    println!(
        "{:<30} {:>8} {:>7} {:>11} {:>10} {:>11} {:>10} {:>9} {:>8}  target",
        "instance",
        "len ours",
        "len FD",
        "exp ours",
        "exp FD",
        "search ours",
        "search FD",
        "FD/ours",
        "FD cpu"
    );
    for r in rows {
        println!(
            "{:<30} {:>8} {:>7} {:>11} {:>10} {:>11} {:>10} {:>9} {:>8}  {}",
            r.instance,
            fmt_opt(r.ours.length),
            fmt_opt(r.fd.length),
            fmt_opt(r.ours.expanded),
            fmt_opt(r.fd.expanded),
            fmt_secs(r.ours.search_cpu_s),
            fmt_secs(r.fd.search_time_s),
            r.ratio
                .map(|x| format!("{x:.2}x"))
                .unwrap_or_else(|| "-".into()),
            r.fd.cpu_s
                .map(|x| format!("{x:.2}"))
                .unwrap_or_else(|| "-".into()),
            if r.target_met {
                "met"
            } else if r.ours.status != "solved" || r.fd.status != "solved" {
                "n/a"
            } else {
                "MISSED"
            }
        );
        if r.ours.status != "solved" {
            println!("    ours: {}", r.ours.status);
        }
        if r.fd.status != "solved" {
            println!(
                "    FD: {} {}",
                r.fd.status,
                r.fd.error.as_deref().unwrap_or("")
            );
        }
    }
    let met = rows.iter().filter(|r| r.target_met).count();
    println!(
        "search seconds: ours = CPU of hFF construction + A* (median of {repeat}); FD = its \
         \"Search time\" (median); FD cpu = whole FD process tree (median).\n\
         target (FD/ours >= {TARGET_RATIO} and our plan no longer): met on {met} of {} instance(s)",
        rows.len()
    );
}
