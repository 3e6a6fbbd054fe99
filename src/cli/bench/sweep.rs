//! `plahx bench sweep`: the sensitivity analysis of the paper's Figures 3–4 — success rate
//! and CPU time of the population search over a grid of N_pop × l_max.
//!
//! By default the fallback and the polishing search are off, so success and time measure the
//! pure method (with the fallback every solvable task succeeds). Each run is single-threaded; runs execute in parallel and
//! each is timed by its own thread's CPU clock, so the numbers do not depend on `--jobs`.

use super::baselines::thread_cpu_seconds;
use crate::cli::Exit;
use clap::Args;
use plahx_core::ground::ground;
use plahx_core::pddl::{load_task, LiftedTask};
use plahx_core::plahx::{ConflictMode, PlahxConfig, RunLimits, SubspaceLimit};
use plahx_core::planner::{plahx_and_validate, Status};
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Benchmark directory written by `plahx bench generate` (domain.pddl, index.jsonl);
    /// repeat for several domains.
    #[arg(long = "bench", value_name = "DIR", required = true)]
    benches: Vec<PathBuf>,
    /// Instances per benchmark (the first N of index.jsonl).
    #[arg(long, default_value_t = 20)]
    instances: usize,
    /// N_pop values.
    #[arg(long, value_delimiter = ',', default_value = "1,3,6,11,16,21")]
    pop: Vec<usize>,
    /// l_max values.
    #[arg(long, value_delimiter = ',', default_value = "5,7,11,15,19,23")]
    max_subspace: Vec<usize>,
    /// Seed of every run.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// CPU-independent wall-clock limit of one run, in seconds.
    #[arg(long, default_value_t = 60.0)]
    time_limit: f64,
    /// Keep the full-space fallback and polishing on (success is then about the whole
    /// planner).
    #[arg(long)]
    fallback: bool,
    /// Switch the conflict recorder off (the ablation).
    #[arg(long)]
    no_conflicts: bool,
    /// Runs in parallel.
    #[arg(long, default_value_t = std::thread::available_parallelism().map_or(1, |n| n.get()))]
    jobs: usize,
    /// Write sweep.jsonl and sweep.svg here.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print one JSON object per grid cell instead of tables.
    #[arg(long)]
    json: bool,
}

struct Instance {
    bench: String,
    id: String,
    task: LiftedTask,
}

/// One grid cell's aggregate.
#[derive(Serialize, Clone, Debug)]
struct Cell {
    bench: String,
    population: usize,
    max_subspace: usize,
    runs: usize,
    solved: usize,
    success_rate: f64,
    mean_cpu_seconds: f64,
    mean_expansions: f64,
}

fn load(args: &SweepArgs) -> Result<Vec<Instance>, String> {
    let mut out = Vec::new();
    for dir in &args.benches {
        let name = dir.file_name().map_or_else(
            || dir.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let index = dir.join("index.jsonl");
        let text = std::fs::read_to_string(&index)
            .map_err(|e| format!("cannot read {}: {e}", index.display()))?;
        for (n, line) in text
            .lines()
            .filter(|l| !l.trim().is_empty())
            .take(args.instances)
            .enumerate()
        {
            let v: serde_json::Value = serde_json::from_str(line)
                .map_err(|e| format!("{}:{}: {e}", index.display(), n + 1))?;
            let (Some(id), Some(problem)) = (v["id"].as_str(), v["problem"].as_str()) else {
                return Err(format!(
                    "{}:{}: an entry needs `id` and `problem`",
                    index.display(),
                    n + 1
                ));
            };
            let (task, _) =
                load_task(dir.join("domain.pddl"), dir.join(problem)).map_err(|d| d.to_string())?;
            out.push(Instance {
                bench: name.clone(),
                id: id.to_string(),
                task,
            });
        }
    }
    Ok(out)
}

pub fn run(a: SweepArgs) -> Exit {
    let instances = match load(&a) {
        Ok(i) if !i.is_empty() => i,
        Ok(_) => {
            eprintln!("error: no instances found");
            return Exit::InputError;
        }
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::InputError;
        }
    };
    let grounded: Vec<_> = instances.iter().map(|i| ground(&i.task)).collect();
    let grid: Vec<(usize, usize)> = a
        .pop
        .iter()
        .flat_map(|&p| a.max_subspace.iter().map(move |&l| (p, l)))
        .collect();
    let jobs: Vec<(usize, usize, usize)> = grid
        .iter()
        .flat_map(|&(p, l)| (0..instances.len()).map(move |i| (p, l, i)))
        .collect();
    eprintln!(
        "sweep: {} instances × {} configurations = {} runs on {} threads",
        instances.len(),
        grid.len(),
        jobs.len(),
        a.jobs
    );
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(a.jobs.max(1))
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::Failure;
        }
    };
    let done = std::sync::atomic::AtomicUsize::new(0);
    let started = Instant::now();
    let results: Vec<(usize, usize, usize, bool, f64, u64)> = pool.install(|| {
        jobs.par_iter()
            .map(|&(p, l, i)| {
                let config = PlahxConfig {
                    population: p,
                    max_subspace: SubspaceLimit::Fixed(l),
                    seed: a.seed,
                    fallback: a.fallback,
                    // The pure method returns the population's plan unpolished.
                    polish_expansions: if a.fallback {
                        PlahxConfig::default().polish_expansions
                    } else {
                        0
                    },
                    islands: 1,
                    conflicts: if a.no_conflicts {
                        ConflictMode::Off
                    } else {
                        ConflictMode::Search
                    },
                    ..PlahxConfig::default()
                };
                let limits = RunLimits {
                    time: Some(Duration::from_secs_f64(a.time_limit)),
                    cancel: None,
                };
                let cpu = thread_cpu_seconds();
                let r = plahx_and_validate(
                    &instances[i].task,
                    &grounded[i],
                    &config,
                    &limits,
                    Instant::now(),
                );
                let cpu = thread_cpu_seconds() - cpu;
                let (solved, expanded) = match &r {
                    Ok(r) => (r.status == Status::Solved, r.expanded),
                    Err(_) => (false, 0),
                };
                if let Ok(r) = &r {
                    if r.status == Status::InternalError {
                        eprintln!(
                            "error: {} {}: {}",
                            instances[i].bench,
                            instances[i].id,
                            r.reason.as_deref().unwrap_or("")
                        );
                    }
                }
                let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                if n.is_multiple_of(200) || n == jobs.len() {
                    eprintln!(
                        "  {n}/{} runs, {:.0}s",
                        jobs.len(),
                        started.elapsed().as_secs_f64()
                    );
                }
                (p, l, i, solved, cpu, expanded)
            })
            .collect()
    });
    let mut benches: Vec<String> = instances.iter().map(|i| i.bench.clone()).collect();
    benches.dedup();
    let mut cells = Vec::new();
    for b in &benches {
        for &(p, l) in &grid {
            let runs: Vec<_> = results
                .iter()
                .filter(|r| r.0 == p && r.1 == l && &instances[r.2].bench == b)
                .collect();
            let solved = runs.iter().filter(|r| r.3).count();
            let n = runs.len().max(1) as f64;
            cells.push(Cell {
                bench: b.clone(),
                population: p,
                max_subspace: l,
                runs: runs.len(),
                solved,
                success_rate: solved as f64 / n,
                mean_cpu_seconds: runs.iter().map(|r| r.4).sum::<f64>() / n,
                mean_expansions: runs.iter().map(|r| r.5 as f64).sum::<f64>() / n,
            });
        }
    }
    if a.json {
        for c in &cells {
            println!("{}", serde_json::to_string(c).expect("cells serialise"));
        }
    } else {
        for b in &benches {
            println!(
                "\n{b}: success % / mean CPU ms per run (rows N_pop, columns l_max){}",
                if a.fallback {
                    ", fallback on"
                } else {
                    ", pure method (no fallback)"
                }
            );
            print!("{:>7}", "N_pop");
            for l in &a.max_subspace {
                print!(" {:>14}", format!("l_max={l}"));
            }
            println!();
            for &p in &a.pop {
                print!("{p:>7}");
                for &l in &a.max_subspace {
                    let c = cells
                        .iter()
                        .find(|c| &c.bench == b && c.population == p && c.max_subspace == l)
                        .unwrap();
                    print!(
                        " {:>14}",
                        format!(
                            "{:.0}% {:.1}",
                            c.success_rate * 100.0,
                            c.mean_cpu_seconds * 1e3
                        )
                    );
                }
                println!();
            }
        }
    }
    if let Some(dir) = &a.out {
        if let Err(e) = write_outputs(dir, &cells, &benches, &a) {
            eprintln!("error: {e}");
            return Exit::Failure;
        }
        eprintln!("wrote {0}/sweep.jsonl and {0}/sweep.svg", dir.display());
    }
    Exit::Success
}

fn write_outputs(
    dir: &std::path::Path,
    cells: &[Cell],
    benches: &[String],
    a: &SweepArgs,
) -> Result<(), String> {
    use super::svg::{render, Panel, Series};
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let lines: String = cells
        .iter()
        .map(|c| serde_json::to_string(c).unwrap() + "\n")
        .collect();
    std::fs::write(dir.join("sweep.jsonl"), lines).map_err(|e| e.to_string())?;
    // Marginals, as the paper plots them: each value of one parameter averaged over the other.
    let series = |by_pop: bool, metric: &dyn Fn(&Cell) -> f64| -> Vec<Series> {
        benches
            .iter()
            .map(|b| {
                let keys: &[usize] = if by_pop { &a.pop } else { &a.max_subspace };
                let points = keys
                    .iter()
                    .map(|&k| {
                        let sel: Vec<&Cell> = cells
                            .iter()
                            .filter(|c| {
                                &c.bench == b
                                    && if by_pop {
                                        c.population == k
                                    } else {
                                        c.max_subspace == k
                                    }
                            })
                            .collect();
                        (
                            k as f64,
                            sel.iter().map(|c| metric(c)).sum::<f64>() / sel.len().max(1) as f64,
                        )
                    })
                    .collect();
                Series {
                    label: b.clone(),
                    points,
                }
            })
            .collect()
    };
    let success = |c: &Cell| c.success_rate * 100.0;
    let time = |c: &Cell| c.mean_cpu_seconds;
    let panels = vec![
        Panel {
            title: "Planning success vs N_pop".into(),
            x_label: "N_pop".into(),
            y_label: "success (%)".into(),
            series: series(true, &success),
        },
        Panel {
            title: "Planning time vs N_pop".into(),
            x_label: "N_pop".into(),
            y_label: "CPU s per run".into(),
            series: series(true, &time),
        },
        Panel {
            title: "Planning success vs l_max".into(),
            x_label: "l_max".into(),
            y_label: "success (%)".into(),
            series: series(false, &success),
        },
        Panel {
            title: "Planning time vs l_max".into(),
            x_label: "l_max".into(),
            y_label: "CPU s per run".into(),
            series: series(false, &time),
        },
    ];
    std::fs::write(dir.join("sweep.svg"), render(&panels)).map_err(|e| e.to_string())
}
