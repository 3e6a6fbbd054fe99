//! Runs PLAHX's default configuration N times in one process on one task and prints the
//! time per run: a loop for `perf record` on tasks too small to profile one run at a time
//! (`cargo run -p plahx-core --release --example repeat -- DOMAIN PROBLEM N [SEED]`).

use plahx_core::{ground::ground, pddl::load_task, plahx};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = || -> ! {
        eprintln!("usage: repeat DOMAIN PROBLEM N [SEED]");
        std::process::exit(2)
    };
    if args.len() < 4 {
        usage();
    }
    let runs: usize = args[3].parse().unwrap_or_else(|_| usage());
    let seed: u64 = args
        .get(4)
        .map_or(Ok(17), |s| s.parse())
        .unwrap_or_else(|_| usage());
    let (task, _) = load_task(&args[1], &args[2]).unwrap_or_else(|d| {
        eprintln!("{d}");
        std::process::exit(2)
    });
    let task = ground(&task);
    let config = plahx::PlahxConfig {
        seed,
        ..Default::default()
    };
    let started = Instant::now();
    let mut cost = None;
    for _ in 0..runs {
        let report = plahx::run(&task, &config, &plahx::RunLimits::default()).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(1)
        });
        cost = report.cost;
    }
    let per_run = started.elapsed().as_secs_f64() / runs.max(1) as f64;
    println!("{:.1} us/run, cost {cost:?}", per_run * 1e6);
}
