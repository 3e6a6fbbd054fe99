//! `plahx bench ground`: what mutex pruning removes and what it costs, on IPC instances,
//! beside Fast Downward's translator operator counts.
//!
//! Each instance is parsed once, then grounded `--repeat` times in three settings, in turn, in
//! this process: without mutex pruning ("off"), with the invariants only ("inv", h² off), and
//! with the defaults ("on": invariants, then h² on tasks up to its size limit). Times are this
//! thread's CPU clock, medians per setting; the ratio is on over off (same run, so machine load
//! affects both alike). With `--fd`, Fast Downward's driver runs its translator alone (`--translate`) on the
//! same files and its "Translator operators" line is reported beside ours.

use super::baselines::{fast_downward, median, thread_cpu_seconds, FastDownward};
use crate::cli::Exit;
use clap::Args;
use plahx_core::ground::{ground_with, GroundOptions, GroundTask, H2Mode};
use plahx_core::pddl::load_task;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct GroundBenchArgs {
    /// The benchmark instances (a directory with `benchmarks/`); default as for `bench compare`.
    #[arg(long, value_name = "DIR")]
    shared: Option<PathBuf>,
    /// Instances as FOLDER/PROBLEM (under benchmarks/ipc/downward-benchmarks, or `hanoi/…`
    /// under benchmarks/ipc/classical-domains/classical), comma-separated. Default: the
    /// `--per-folder` smallest problems of every IPC folder.
    #[arg(long, value_name = "SET")]
    ipc: Option<String>,
    /// Problems per folder when `--ipc` is not given.
    #[arg(long, value_name = "N", default_value_t = 3)]
    per_folder: usize,
    /// Groundings per instance and setting; the median time is reported.
    #[arg(long, value_name = "N", default_value_t = 5)]
    repeat: usize,
    /// Also run Fast Downward's translator and report its operator count.
    #[arg(long)]
    fd: bool,
    /// Fast Downward's driver for --fd [default: $FAST_DOWNWARD, else the up-fast-downward
    /// Python package].
    #[arg(long, value_name = "PATH")]
    fast_downward: Option<PathBuf>,
    /// One JSON object per instance, then one per folder.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize, Debug, Default, Clone)]
struct Row {
    folder: String,
    instance: String,
    actions_off: usize,
    actions_invariants: usize,
    actions_on: usize,
    facts_off: usize,
    facts_on: usize,
    fd_operators: Option<usize>,
    mutex_groups: usize,
    h2_ran: bool,
    cpu_s_off: f64,
    cpu_s_invariants: f64,
    cpu_s_on: f64,
}

struct Instance {
    folder: String,
    name: String,
    domain: PathBuf,
    problem: PathBuf,
}

fn folder_dir(shared: &Path, folder: &str) -> PathBuf {
    let fd_bench = shared.join("benchmarks/ipc/downward-benchmarks");
    if fd_bench.join(folder).is_dir() {
        fd_bench.join(folder)
    } else {
        shared
            .join("benchmarks/ipc/classical-domains/classical")
            .join(folder)
    }
}

fn instances(a: &GroundBenchArgs, shared: &Path) -> Result<Vec<Instance>, String> {
    let items: Vec<String> = match &a.ipc {
        Some(list) => list
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(String::from)
            .collect(),
        None => default_items(shared, a.per_folder)?,
    };
    let mut out = Vec::new();
    for item in items {
        let (folder, problem) = item
            .rsplit_once('/')
            .ok_or_else(|| format!("instance `{item}`: expected FOLDER/PROBLEM"))?;
        let dir = folder_dir(shared, folder);
        let inst = Instance {
            folder: folder.to_string(),
            name: problem.trim_end_matches(".pddl").to_string(),
            domain: dir.join("domain.pddl"),
            problem: dir.join(format!("{}.pddl", problem.trim_end_matches(".pddl"))),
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

/// The `n` smallest problem files (by size, then name) of every IPC folder.
fn default_items(shared: &Path, n: usize) -> Result<Vec<String>, String> {
    let fd_bench = shared.join("benchmarks/ipc/downward-benchmarks");
    let mut folders: Vec<String> = std::fs::read_dir(&fd_bench)
        .map_err(|e| format!("cannot read {}: {e}", fd_bench.display()))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("domain.pddl").is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    folders.sort();
    if folder_dir(shared, "hanoi").join("domain.pddl").is_file() {
        folders.push("hanoi".into());
    }
    let mut items = Vec::new();
    for folder in folders {
        let dir = folder_dir(shared, &folder);
        let mut problems: Vec<(u64, String)> = std::fs::read_dir(&dir)
            .map_err(|e| format!("cannot read {}: {e}", dir.display()))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|f| f.ends_with(".pddl") && f != "domain.pddl")
            .map(|f| {
                let size = std::fs::metadata(dir.join(&f)).map_or(0, |m| m.len());
                (size, f)
            })
            .collect();
        problems.sort();
        items.extend(
            problems
                .into_iter()
                .take(n)
                .map(|(_, f)| format!("{folder}/{}", f.trim_end_matches(".pddl"))),
        );
    }
    Ok(items)
}

fn measure(
    inst: &Instance,
    fd: Option<&FastDownward>,
    a: &GroundBenchArgs,
    work: &Path,
) -> Result<Row, String> {
    let lifted = load_task(&inst.domain, &inst.problem)
        .map_err(|d| format!("{}: {}", inst.problem.display(), d.message))?
        .0;
    let settings = [
        GroundOptions {
            mutex_pruning: false,
            ..GroundOptions::default()
        },
        GroundOptions {
            h2: H2Mode::Never,
            ..GroundOptions::default()
        },
        GroundOptions::default(),
    ];
    let mut times: [Vec<f64>; 3] = Default::default();
    let mut last: Vec<GroundTask> = Vec::new();
    for _ in 0..a.repeat.max(1) {
        last.clear();
        for (options, t) in settings.iter().zip(&mut times) {
            let c0 = thread_cpu_seconds();
            last.push(ground_with(&lifted, options));
            t.push(thread_cpu_seconds() - c0);
        }
    }
    let [off, inv, on] = [&last[0], &last[1], &last[2]];
    let cpu = |i: usize| median(&times[i]).unwrap_or(0.0);
    Ok(Row {
        folder: inst.folder.clone(),
        instance: inst.name.clone(),
        actions_off: off.stats.actions,
        actions_invariants: inv.stats.actions,
        actions_on: on.stats.actions,
        facts_off: off.stats.facts,
        facts_on: on.stats.facts,
        fd_operators: match fd {
            Some(fd) => Some(plahx_worker::fast_downward::translator_operators(
                fd,
                &inst.domain,
                &inst.problem,
                work,
            )?),
            None => None,
        },
        mutex_groups: on.stats.mutex_groups,
        h2_ran: on.stats.h2,
        cpu_s_off: cpu(0),
        cpu_s_invariants: cpu(1),
        cpu_s_on: cpu(2),
    })
}

fn fmt_fd(v: Option<usize>) -> String {
    v.map_or_else(|| "-".into(), |n| n.to_string())
}

fn print_table(rows: &[Row]) {
    println!(
        "{:<12} {:<18} {:>8} {:>8} {:>8} {:>8} {:>7} {:>7} {:>6} {:>3} {:>10} {:>10} {:>10} {:>6}",
        "folder",
        "instance",
        "|A| off",
        "|A| inv",
        "|A| on",
        "FD ops",
        "|F| off",
        "|F| on",
        "groups",
        "h²",
        "cpu off s",
        "cpu inv s",
        "cpu on s",
        "on/off"
    );
    for r in rows {
        println!(
            "{:<12} {:<18} {:>8} {:>8} {:>8} {:>8} {:>7} {:>7} {:>6} {:>3} {:>10.5} {:>10.5} {:>10.5} {:>6.2}",
            r.folder,
            r.instance,
            r.actions_off,
            r.actions_invariants,
            r.actions_on,
            fmt_fd(r.fd_operators),
            r.facts_off,
            r.facts_on,
            r.mutex_groups,
            if r.h2_ran { "yes" } else { "no" },
            r.cpu_s_off,
            r.cpu_s_invariants,
            r.cpu_s_on,
            r.cpu_s_on / r.cpu_s_off.max(1e-9)
        );
    }
}

/// Per folder: summed counts and times, and the ratio of the summed times.
fn summaries(rows: &[Row]) -> Vec<Row> {
    let mut out: Vec<Row> = Vec::new();
    for r in rows {
        let i = match out.iter().position(|s| s.folder == r.folder) {
            Some(i) => i,
            None => {
                out.push(Row {
                    folder: r.folder.clone(),
                    instance: "(sum)".into(),
                    fd_operators: r.fd_operators.map(|_| 0),
                    ..Row::default()
                });
                out.len() - 1
            }
        };
        let s = &mut out[i];
        s.actions_off += r.actions_off;
        s.actions_invariants += r.actions_invariants;
        s.actions_on += r.actions_on;
        s.facts_off += r.facts_off;
        s.facts_on += r.facts_on;
        s.mutex_groups += r.mutex_groups;
        s.h2_ran |= r.h2_ran;
        s.fd_operators = s.fd_operators.zip(r.fd_operators).map(|(x, y)| x + y);
        s.cpu_s_off += r.cpu_s_off;
        s.cpu_s_invariants += r.cpu_s_invariants;
        s.cpu_s_on += r.cpu_s_on;
    }
    out
}

pub fn run(a: GroundBenchArgs) -> Exit {
    super::exit_of(measure_all(&a))
}

fn measure_all(a: &GroundBenchArgs) -> Result<Exit, Exit> {
    let shared = super::timing_shared_dir(&a.shared)?;
    let insts = super::input(instances(a, &shared))?;
    let fd = super::input(a.fd.then(|| fast_downward(&a.fast_downward)).transpose())?;
    let work = std::env::temp_dir().join(format!("plahx-bench-ground-{}", std::process::id()));
    let mut rows = Vec::new();
    for (k, inst) in insts.iter().enumerate() {
        eprintln!("[{}/{}] {}/{}", k + 1, insts.len(), inst.folder, inst.name);
        match measure(inst, fd.as_ref(), a, &work) {
            Ok(row) => {
                if a.json {
                    println!("{}", serde_json::to_string(&row).expect("rows serialise"));
                }
                rows.push(row);
            }
            Err(e) => {
                eprintln!("error: {e}");
                let _ = std::fs::remove_dir_all(&work);
                return Err(Exit::Failure);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&work);
    let sums = summaries(&rows);
    if a.json {
        for s in &sums {
            println!("{}", serde_json::to_string(s).expect("rows serialise"));
        }
    } else {
        print_table(&rows);
        println!();
        print_table(&sums);
    }
    Ok(Exit::Success)
}
