//! `plahx bench sweep`: the sensitivity analysis of the paper's Figures 3–4 — success rate
//! and CPU time of the population search over a grid of N_pop × l_max.
//!
//! It is a spec run by the sweep engine (`plahx sweep`), written from the flags: the bench
//! directories, `[grid] population × max_subspace`, one seed, and by default the fallback and
//! the polishing search off, so success and time measure the pure method (with the fallback
//! every solvable task succeeds). `experiments/paper-figures-3-4.toml` is the same spec as a
//! file. Jobs run whole on single-threaded workers; time is each job's CPU seconds on its
//! worker, so the numbers do not depend on `--jobs`.

use crate::cli::sweep::results::ResultLine;
use crate::cli::sweep::{run_spec, spec::Spec, Options, SweepError, Target};
use crate::cli::Exit;
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;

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
    /// Workers of the single-machine cluster the sweep starts (one job each at a time).
    #[arg(long, default_value_t = std::thread::available_parallelism().map_or(1, |n| n.get()))]
    jobs: usize,
    /// Keep the sweep here: results.jsonl (a rerun skips finished jobs), sweep.jsonl (the
    /// cells), and the report (report.md, fig-population.svg/png, fig-max_subspace.svg/png).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print one JSON object per grid cell instead of tables.
    #[arg(long)]
    json: bool,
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

/// The spec these flags describe.
fn spec(a: &SweepArgs) -> Spec {
    let ints = |v: &[usize]| v.iter().map(|&x| toml::Value::Integer(x as i64)).collect();
    let mut plahx = toml::Table::new();
    plahx.insert("islands".into(), 1.into());
    // The figures' termination: the paper's N_stop (the default has none).
    plahx.insert("stop_after".into(), 2.into());
    plahx.insert("fallback".into(), a.fallback.into());
    if !a.fallback {
        // The pure method returns the population's plan unpolished.
        plahx.insert("polish_expansions".into(), 0.into());
    }
    if a.no_conflicts {
        plahx.insert("conflicts".into(), "off".into());
    }
    Spec {
        title: Some("Population search over N_pop × l_max (bench sweep)".into()),
        bench: a.benches.clone(),
        instances: Some(a.instances),
        planners: vec!["plahx".into()],
        seeds: vec![a.seed],
        time_limit: a.time_limit,
        heuristic: "ff".into(),
        spread: "never".into(),
        plahx,
        grid: [
            ("population".to_string(), ints(&a.pop)),
            ("max_subspace".to_string(), ints(&a.max_subspace)),
        ]
        .into_iter()
        .collect(),
        ..Spec::default()
    }
}

pub fn run(a: SweepArgs) -> Exit {
    let spec = spec(&a);
    let scratch = match tempfile::tempdir() {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: cannot create a temporary directory: {e}");
            return Exit::Failure;
        }
    };
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| scratch.path().to_path_buf());
    let options = Options {
        target: Target {
            cluster: None,
            token_file: None,
            workers: Some(a.jobs.max(1)),
            transport: "shm".into(),
            in_flight: None,
        },
        fast_downward: None,
        shard: None,
        retry_failed: false,
        list: false,
        quiet: false,
    };
    let summary = match run_spec(&spec, std::path::Path::new("."), &dir, &options) {
        Ok(s) => s,
        Err(SweepError::Input(e)) => {
            eprintln!("error: {e}");
            return Exit::InputError;
        }
        Err(SweepError::Run(e)) => {
            eprintln!("error: {e}");
            return Exit::Failure;
        }
    };
    if summary.interrupted {
        return Exit::Interrupted;
    }
    let lines = match crate::cli::sweep::results::read_all(&dir) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::Failure;
        }
    };
    let mut benches: Vec<String> = lines.iter().map(|l| l.group.clone()).collect();
    benches.sort();
    benches.dedup();
    let cells = cells(&a, &benches, &lines);
    if a.json {
        for c in &cells {
            println!("{}", serde_json::to_string(c).expect("cells serialise"));
        }
    } else {
        print_tables(&a, &benches, &cells);
    }
    if let Some(dir) = &a.out {
        let text: String = cells
            .iter()
            .map(|c| serde_json::to_string(c).expect("cells serialise") + "\n")
            .collect();
        if let Err(e) = std::fs::write(dir.join("sweep.jsonl"), text) {
            eprintln!(
                "error: cannot write {}: {e}",
                dir.join("sweep.jsonl").display()
            );
            return Exit::Failure;
        }
        if let Err(
            crate::cli::report::ReportError::Input(e) | crate::cli::report::ReportError::Output(e),
        ) = crate::cli::report::write_report(dir)
        {
            eprintln!("error: {e}");
            return Exit::Failure;
        }
        eprintln!(
            "wrote {0}/sweep.jsonl and the report {0}/report.md",
            dir.display()
        );
    }
    Exit::Success
}

fn cells(a: &SweepArgs, benches: &[String], lines: &[ResultLine]) -> Vec<Cell> {
    let param =
        |l: &ResultLine, k: &str| l.params.get(k).and_then(|v| v.as_u64()).map(|v| v as usize);
    let mut cells = Vec::new();
    for b in benches {
        for &p in &a.pop {
            for &l in &a.max_subspace {
                let runs: Vec<&ResultLine> = lines
                    .iter()
                    .filter(|r| {
                        &r.group == b
                            && param(r, "population") == Some(p)
                            && param(r, "max_subspace") == Some(l)
                    })
                    .collect();
                let solved = runs.iter().filter(|r| r.status == "solved").count();
                let n = runs.len().max(1) as f64;
                cells.push(Cell {
                    bench: b.clone(),
                    population: p,
                    max_subspace: l,
                    runs: runs.len(),
                    solved,
                    success_rate: solved as f64 / n,
                    mean_cpu_seconds: runs
                        .iter()
                        .map(|r| r.cpu_seconds.unwrap_or(0.0))
                        .sum::<f64>()
                        / n,
                    mean_expansions: runs.iter().map(|r| r.expansions as f64).sum::<f64>() / n,
                });
            }
        }
    }
    cells
}

fn print_tables(a: &SweepArgs, benches: &[String], cells: &[Cell]) {
    for b in benches {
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
                if let Some(c) = cells
                    .iter()
                    .find(|c| &c.bench == b && c.population == p && c.max_subspace == l)
                {
                    print!(
                        " {:>14}",
                        format!(
                            "{:.0}% {:.1}",
                            c.success_rate * 100.0,
                            c.mean_cpu_seconds * 1e3
                        )
                    );
                }
            }
            println!();
        }
    }
}
