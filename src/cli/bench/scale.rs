//! `plahx bench scale`: PLAHX's default (anytime) configuration on IPC instances larger than
//! the paper's, beside Fast Downward's `lama-first` and `astar(ff())` and our GBFS (issue 8).
//!
//! Per domain it prints coverage, the population share (plans that came from the population
//! rather than the fallback or the polishing search), the summed plan lengths against
//! lama-first's over the instances both solved (and how many plans are no longer than
//! lama-first's), the gap to LM-cut's bound, and the median per-instance CPU-time ratio
//! plahx / lama-first. Timing as in `bench planners` (ours: this thread's CPU from parsing to
//! the validated plan; Fast Downward: its process tree).
//!
//! With `--pop 20,80,…` it runs the N_pop scaling experiment instead: PLAHX only, once per
//! population size, with islands of 20 members (N_pop / 20 islands, at least one), and prints
//! success, seconds to the first plan, the best cost and the source per N_pop.

use super::baselines::{fast_downward, median, shared_dir, FastDownward};
use super::scale_runs::{bench_config, fd, run_ours, Instance, Run};
use crate::cli::Exit;
use clap::Args;
use plahx_core::plahx::PlahxConfig;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Instances beyond the paper's sizes, three per IPC set, the larger ones of issue 8's table.
const DEFAULT_SET: &str = "blocks/probBLOCKS-11-0,blocks/probBLOCKS-13-0,blocks/probBLOCKS-15-0,\
gripper/prob05,gripper/prob07,gripper/prob10,\
logistics00/probLOGISTICS-9-0,logistics00/probLOGISTICS-12-0,logistics00/probLOGISTICS-15-0,\
logistics98/prob01,logistics98/prob02,logistics98/prob05,\
depot/p03,depot/p04,depot/p07,\
miconic/s10-0,miconic/s15-0,miconic/s20-0,\
hanoi/pfile6,hanoi/pfile7,hanoi/pfile8";

const PLANNERS: [&str; 4] = ["plahx", "gbfs", "fd-lama-first", "fd-astar-ff"];
const LAMA: usize = 2;

#[derive(Args, Debug)]
pub struct ScaleArgs {
    /// The benchmark instances (a directory with `benchmarks/`); default as for `bench compare`.
    #[arg(long, value_name = "DIR")]
    shared: Option<PathBuf>,
    /// Fast Downward's driver [default: $FAST_DOWNWARD, else the up-fast-downward package].
    #[arg(long, value_name = "PATH")]
    fast_downward: Option<PathBuf>,
    /// IPC instances as FOLDER/PROBLEM (under benchmarks/ipc/downward-benchmarks, or
    /// `hanoi/…` under benchmarks/ipc/classical-domains/classical), comma-separated.
    #[arg(long, value_name = "SET", default_value = DEFAULT_SET)]
    ipc: String,
    /// Seed of PLAHX.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Time limit per run in seconds (ours: wall-clock; Fast Downward: CPU).
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    timeout: f64,
    /// Run the N_pop scaling experiment with these population sizes (PLAHX only, islands of
    /// 20 members each).
    #[arg(long, value_name = "N,N,…", value_delimiter = ',')]
    pop: Vec<usize>,
    /// Run PLAHX with the paper's configuration (`plan --paper`) instead of the default.
    #[arg(long)]
    paper: bool,
    /// PLAHX's configuration (TOML, as for `plan --config`; over the paper's with --paper).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// One JSON object per instance, then one per domain summary.
    #[arg(long)]
    json: bool,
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
    instances: usize,
    /// Instances solved by each of [`PLANNERS`], in order.
    solved: Vec<usize>,
    /// PLAHX plans from the population / PLAHX plans.
    from_population: usize,
    /// Instances both PLAHX and lama-first solved, and of those where PLAHX's plan is no
    /// longer.
    both_with_lama: usize,
    not_longer_than_lama: usize,
    /// Σ length of PLAHX and of lama-first over `both_with_lama`.
    plahx_length_sum: u64,
    lama_length_sum: u64,
    /// Σ (PLAHX length − LM-cut(s_I)) over PLAHX's plans with a bound (unit costs).
    gap_to_lmcut: u64,
    /// The median over `both_with_lama` of PLAHX's CPU seconds / lama-first's.
    median_cpu_ratio: Option<f64>,
}

pub fn run(a: ScaleArgs) -> Exit {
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
    let insts = match ipc_instances(&a.ipc, &shared) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::InputError;
        }
    };
    let config = match bench_config(a.config.as_deref(), a.paper, a.seed) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::InputError;
        }
    };
    if a.pop.is_empty() {
        let fd = match fast_downward(&a.fast_downward) {
            Ok(fd) => fd,
            Err(e) => {
                eprintln!("error: {e}");
                return Exit::InputError;
            }
        };
        compare(&a, &fd, &insts, &config)
    } else {
        pop_scaling(&a, &insts, &config)
    }
}

fn ipc_instances(list: &str, shared: &Path) -> Result<Vec<Instance>, String> {
    let fd_bench = shared.join("benchmarks/ipc/downward-benchmarks");
    let classical = shared.join("benchmarks/ipc/classical-domains/classical");
    let mut out = Vec::new();
    for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (folder, problem) = item
            .rsplit_once('/')
            .ok_or_else(|| format!("instance `{item}`: expected FOLDER/PROBLEM"))?;
        let base = if fd_bench.join(folder).is_dir() {
            fd_bench.join(folder)
        } else {
            classical.join(folder)
        };
        let inst = Instance {
            group: folder.to_string(),
            name: problem.to_string(),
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
    Ok(out)
}

fn compare(
    a: &ScaleArgs,
    fd_driver: &FastDownward,
    insts: &[Instance],
    config: &PlahxConfig,
) -> Exit {
    let mut rows = Vec::new();
    for (k, inst) in insts.iter().enumerate() {
        eprintln!("[{}/{}] {} {}", k + 1, insts.len(), inst.group, inst.name);
        let runs: Vec<Run> = PLANNERS
            .iter()
            .map(|&p| {
                if p.starts_with("fd-") {
                    fd(p, inst, fd_driver, a.timeout)
                } else {
                    run_ours(p, inst, a.timeout, config)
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
    let groups = super::groups_in_order(rows.iter().map(|r| r.group.as_str()));
    let mut summaries: Vec<Summary> = groups
        .iter()
        .map(|g| {
            summarise(
                g,
                &rows.iter().filter(|r| &r.group == g).collect::<Vec<_>>(),
            )
        })
        .collect();
    summaries.push(summarise("total", &rows.iter().collect::<Vec<_>>()));
    if a.json {
        for s in &summaries {
            println!("{}", serde_json::to_string(s).expect("summaries serialise"));
        }
    } else {
        print_compare(&rows, &summaries);
    }
    Exit::Success
}

/// PLAHX's run of a row.
fn plahx<'r>(row: &&'r Row) -> &'r Run {
    &row.runs[0]
}

fn summarise(group: &str, rows: &[&Row]) -> Summary {
    let both: Vec<&&Row> = rows
        .iter()
        .filter(|r| plahx(r).length.is_some() && r.runs[LAMA].length.is_some())
        .collect();
    let ratios: Vec<f64> = both
        .iter()
        .filter_map(|r| Some(plahx(r).cpu_s? / r.runs[LAMA].cpu_s?.max(1e-9)))
        .collect();
    Summary {
        group: group.to_string(),
        instances: rows.len(),
        solved: (0..PLANNERS.len())
            .map(|i| rows.iter().filter(|r| r.runs[i].length.is_some()).count())
            .collect(),
        from_population: rows
            .iter()
            .filter(|r| plahx(r).source.as_deref() == Some("population"))
            .count(),
        both_with_lama: both.len(),
        not_longer_than_lama: both
            .iter()
            .filter(|r| plahx(r).length <= r.runs[LAMA].length)
            .count(),
        plahx_length_sum: both.iter().filter_map(|r| plahx(r).length).sum(),
        lama_length_sum: both.iter().filter_map(|r| r.runs[LAMA].length).sum(),
        gap_to_lmcut: rows
            .iter()
            .filter_map(|r| {
                let p = plahx(r);
                Some(p.length?.saturating_sub(p.lower_bound? as u64))
            })
            .sum(),
        median_cpu_ratio: median(&ratios),
    }
}

fn print_compare(rows: &[Row], summaries: &[Summary]) {
    let cell = |r: &Run| match (r.length, r.cpu_s) {
        (Some(l), Some(c)) => format!("{l} {c:.2}s"),
        _ => r.status.chars().take(12).collect(),
    };
    println!(
        "{:<12} {:<18} {:>14} {:>10} {:>14} {:>14} {:>14}",
        "domain", "instance", "plahx", "source", "gbfs", "fd-lama-first", "fd-astar-ff"
    );
    for r in rows {
        print!("{:<12} {:<18}", r.group, r.instance);
        for (i, run) in r.runs.iter().enumerate() {
            print!(" {:>14}", cell(run));
            if i == 0 {
                print!(" {:>10}", run.source.as_deref().unwrap_or("-"));
            }
        }
        println!();
    }
    println!("\n(cells: plan length and CPU seconds; ours from parsing to validated plan, FD its process tree)\n");
    println!(
        "{:<12} {:>9} {:>9} {:>9} {:>9} {:>11} {:>9} {:>17} {:>10} {:>11}",
        "domain",
        "plahx",
        "gbfs",
        "lama",
        "astar-ff",
        "population",
        "≤ lama",
        "Σlen plahx/lama",
        "gap LM-cut",
        "median CPU"
    );
    for s in summaries {
        let cov = |i: usize| format!("{}/{}", s.solved[i], s.instances);
        let lengths = if s.lama_length_sum > 0 {
            format!(
                "{}/{} {:.2}",
                s.plahx_length_sum,
                s.lama_length_sum,
                s.plahx_length_sum as f64 / s.lama_length_sum as f64
            )
        } else {
            "-".into()
        };
        println!(
            "{:<12} {:>9} {:>9} {:>9} {:>9} {:>11} {:>9} {:>17} {:>10} {:>11}",
            s.group,
            cov(0),
            cov(1),
            cov(2),
            cov(3),
            format!("{}/{}", s.from_population, s.solved[0]),
            format!("{}/{}", s.not_longer_than_lama, s.both_with_lama),
            lengths,
            s.gap_to_lmcut,
            s.median_cpu_ratio
                .map_or("-".into(), |x| format!("{x:.2}×"))
        );
    }
    println!("\n(population: plans from the population / plahx plans; median CPU: plahx / lama-first per instance)");
}

#[derive(Serialize, Debug)]
struct PopRow {
    group: String,
    instance: String,
    population: usize,
    islands: usize,
    run: Run,
}

fn pop_scaling(a: &ScaleArgs, insts: &[Instance], base: &PlahxConfig) -> Exit {
    let mut rows = Vec::new();
    for (k, inst) in insts.iter().enumerate() {
        for &n in &a.pop {
            eprintln!(
                "[{}/{}] {} {} N_pop {n}",
                k + 1,
                insts.len(),
                inst.group,
                inst.name
            );
            let islands = (n / 20).max(1);
            let config = PlahxConfig {
                population: n,
                islands,
                ..base.clone()
            };
            if let Err(e) = config.check() {
                eprintln!("error: N_pop {n}: {e}");
                return Exit::InputError;
            }
            let row = PopRow {
                group: inst.group.clone(),
                instance: inst.name.clone(),
                population: n,
                islands,
                run: run_ours("plahx", inst, a.timeout, &config),
            };
            if a.json {
                println!("{}", serde_json::to_string(&row).expect("rows serialise"));
            }
            rows.push(row);
        }
    }
    if !a.json {
        println!(
            "{:<12} {:<18} {:>6} {:>7} {:>8} {:>11} {:>6} {:>8} {:>11}",
            "domain",
            "instance",
            "N_pop",
            "islands",
            "solved",
            "first plan",
            "cost",
            "CPU s",
            "source"
        );
        for r in &rows {
            println!(
                "{:<12} {:<18} {:>6} {:>7} {:>8} {:>11} {:>6} {:>8} {:>11}",
                r.group,
                r.instance,
                r.population,
                r.islands,
                if r.run.length.is_some() { "yes" } else { "no" },
                r.run
                    .first_plan_s
                    .map_or("-".into(), |s| format!("{s:.2}s")),
                r.run.length.map_or("-".into(), |l| l.to_string()),
                r.run.cpu_s.map_or("-".into(), |c| format!("{c:.2}")),
                r.run.source.as_deref().unwrap_or("-")
            );
        }
        println!("\n(first plan: wall seconds from the run's start to its first archived plan; cost: the returned plan's length)");
    }
    Exit::Success
}
