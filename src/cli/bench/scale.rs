//! `plahx bench scale`: PLAHX's default (anytime) configuration on IPC instances larger than
//! the paper's, beside Fast Downward's `lama-first` and `astar(ff())` and our GBFS (issue 8).
//!
//! Per domain it prints coverage, the population share (plans that came from the population
//! rather than the fallback or the polishing search), the summed plan lengths against
//! lama-first's over the instances both solved (and how many plans are no longer than
//! lama-first's), the gap to LM-cut's bound, and the median per-instance CPU-time ratio
//! plahx / lama-first. With `--repeat N` the whole comparison runs N times, one pass after
//! another so that every planner sees the same machine, and each CPU time is the median of
//! its passes: one instance's ratio near 1 is otherwise within the noise of a single run.
//!
//! It is a spec run by the sweep engine, as `bench planners` is: every planner is a job on the
//! one worker of a single-machine cluster, so jobs never compete for the cores; "cpu" is the
//! worker's CPU seconds for the job (parsing to validated plan; Fast Downward: its process
//! tree), and every plan passed our validator on the worker and again on the coordinator.
//!
//! With `--pop 20,80,…` it runs the N_pop scaling experiment instead: PLAHX only, once per
//! population size, with islands of 20 members (N_pop / 20 islands, at least one), and prints
//! success, seconds to the first plan, the best cost and the source per N_pop.

use super::baselines::{instance_keys, ipc_problem_sets, median, rows, run_bench_spec, Row, Run};
use crate::cli::sweep::spec::{ProblemSet, Spec};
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
    /// Fast Downward's driver [default: as `plahx sweep` finds it].
    #[arg(long, value_name = "PATH")]
    fast_downward: Option<PathBuf>,
    /// Keep the sweep here (results.jsonl: a rerun skips finished jobs).
    #[arg(long, value_name = "DIR")]
    work_dir: Option<PathBuf>,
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
    /// Run the whole comparison this many times, one pass after another, and take each
    /// planner's median CPU seconds per instance (plans must not differ between passes).
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    repeat: u32,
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
    super::exit_of(measure_all(&a))
}

fn measure_all(a: &ScaleArgs) -> Result<Exit, Exit> {
    let shared = super::timing_shared_dir(&a.shared)?;
    let sets = super::input(ipc_problem_sets(&a.ipc, &shared, ""))?;
    let config = super::input(bench_config(a.config.as_deref(), a.paper, a.seed))?;
    Ok(if a.pop.is_empty() {
        compare(a, sets, &config)
    } else {
        pop_scaling(a, sets, &config)
    })
}

/// The PLAHX configuration of a benchmark: `file` (over the paper's configuration when
/// `paper`), else the default or the paper's, with `seed`.
fn bench_config(file: Option<&Path>, paper: bool, seed: u64) -> Result<PlahxConfig, String> {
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

/// The spec of one bench run: `planners` on the instances, PLAHX with `config`.
fn spec(
    a: &ScaleArgs,
    sets: Vec<ProblemSet>,
    planners: &[&str],
    config: &PlahxConfig,
) -> Result<Spec, Exit> {
    let plahx = toml::Table::try_from(config).map_err(|e| {
        eprintln!("error: the PLAHX configuration: {e}");
        Exit::Failure
    })?;
    Ok(Spec {
        title: Some("PLAHX at scale (bench scale)".into()),
        problems: sets,
        planners: planners.iter().map(|p| p.to_string()).collect(),
        seeds: vec![config.seed],
        time_limit: a.timeout,
        heuristic: "ff".into(),
        spread: "never".into(),
        plahx,
        ..Spec::default()
    })
}

fn compare(a: &ScaleArgs, sets: Vec<ProblemSet>, config: &PlahxConfig) -> Exit {
    let keys = instance_keys(&sets);
    let spec = match spec(a, sets, &PLANNERS, config) {
        Ok(s) => s,
        Err(exit) => return exit,
    };
    let mut passes = Vec::new();
    for pass in 1..=a.repeat {
        // Each pass keeps its own results, so that a rerun resumes every pass.
        let keep = a.work_dir.as_ref().map(|d| match a.repeat {
            1 => d.clone(),
            _ => d.join(format!("pass-{pass}")),
        });
        if a.repeat > 1 {
            eprintln!("bench scale: pass {pass} of {}", a.repeat);
        }
        match run_bench_spec(&spec, keep.as_deref(), 1, a.fast_downward.clone()) {
            Ok(lines) => passes.push(rows(keys.clone(), &PLANNERS, &lines, false)),
            Err(exit) => return exit,
        }
    }
    let rows = median_of_passes(passes);
    if a.json {
        for row in &rows {
            println!("{}", serde_json::to_string(row).expect("rows serialise"));
        }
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
        print_compare(&rows, &summaries, a.repeat);
    }
    Exit::Success
}

/// The first pass's rows with each run's CPU seconds replaced by their median over the
/// passes (`cpu_s_passes` keeps them all). A run whose plan length changed between passes
/// is reported on stderr: budgets, not the clock, end our runs, so it means a time limit.
fn median_of_passes(mut passes: Vec<Vec<Row>>) -> Vec<Row> {
    let mut merged = passes.remove(0);
    if passes.is_empty() {
        return merged;
    }
    for (i, row) in merged.iter_mut().enumerate() {
        for (j, run) in row.runs.iter_mut().enumerate() {
            let others: Vec<&Run> = passes.iter().map(|p| &p[i].runs[j]).collect();
            if others.iter().any(|o| o.length != run.length) {
                eprintln!(
                    "warning: {} {} {}: the plan length differs between passes",
                    row.group, row.instance, run.planner
                );
            }
            let cpu: Option<Vec<f64>> = std::iter::once(run.cpu_s)
                .chain(others.iter().map(|o| o.cpu_s))
                .collect();
            run.cpu_s = cpu.as_deref().and_then(median);
            run.cpu_s_passes = cpu.unwrap_or_default();
        }
    }
    merged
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
                Some(p.length?.saturating_sub(p.lower_bound?))
            })
            .sum(),
        median_cpu_ratio: median(&ratios),
    }
}

fn print_compare(rows: &[Row], summaries: &[Summary], repeat: u32) {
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
    let of_passes = match repeat {
        1 => String::new(),
        n => format!(", the median of {n} passes"),
    };
    println!("\n(cells: plan length and CPU seconds{of_passes}; ours from parsing to validated plan, FD its process tree)\n");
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

fn pop_scaling(a: &ScaleArgs, sets: Vec<ProblemSet>, base: &PlahxConfig) -> Exit {
    let keys = instance_keys(&sets);
    let mut rows = Vec::new();
    for &n in &a.pop {
        eprintln!("N_pop {n}: {} instance(s)", keys.len());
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
        let sets = sets.iter().map(ProblemSet::clone).collect();
        let keep = a.work_dir.as_ref().map(|d| d.join(format!("pop-{n}")));
        let lines = match spec(a, sets, &["plahx"], &config)
            .and_then(|s| run_bench_spec(&s, keep.as_deref(), 1, a.fast_downward.clone()))
        {
            Ok(l) => l,
            Err(exit) => return exit,
        };
        for (group, instance) in &keys {
            let row = PopRow {
                group: group.clone(),
                instance: instance.clone(),
                population: n,
                islands,
                run: Run::find(&lines, group, instance, "plahx"),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn row(cpu: [Option<f64>; 2]) -> Row {
        Row {
            group: "g".into(),
            instance: "i".into(),
            runs: cpu
                .iter()
                .map(|&c| Run {
                    planner: "p".into(),
                    length: Some(3),
                    cpu_s: c,
                    ..Run::default()
                })
                .collect(),
        }
    }

    #[test]
    fn each_cpu_time_is_the_median_of_its_passes() {
        let passes = vec![
            vec![row([Some(0.9), Some(0.2)])],
            vec![row([Some(0.1), None])],
            vec![row([Some(0.3), Some(0.4)])],
        ];
        let merged = median_of_passes(passes);
        assert_eq!(merged[0].runs[0].cpu_s, Some(0.3));
        assert_eq!(merged[0].runs[0].cpu_s_passes, vec![0.9, 0.1, 0.3]);
        // A pass without a time (unsolved there) leaves no median to report.
        assert_eq!(merged[0].runs[1].cpu_s, None);
    }

    #[test]
    fn one_pass_is_returned_as_it_is() {
        let merged = median_of_passes(vec![vec![row([Some(0.9), None])]]);
        assert_eq!(merged[0].runs[0].cpu_s, Some(0.9));
        assert!(merged[0].runs[0].cpu_s_passes.is_empty());
    }
}
