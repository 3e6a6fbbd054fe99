//! Runs the PLAHX population search on one task and prints its report as JSON: a profiling
//! aid that builds only the core crate
//! (`cargo run -p plahx-core --release --example plahx -- DOMAIN PROBLEM [CONFIG.toml]`).

use plahx_core::{ground::ground, pddl::load_task, plahx};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: plahx DOMAIN PROBLEM [CONFIG.toml]");
        std::process::exit(2);
    }
    let (task, _) = load_task(&args[1], &args[2]).unwrap_or_else(|d| {
        eprintln!("{d}");
        std::process::exit(2)
    });
    let config = match args.get(3) {
        Some(path) => {
            plahx::PlahxConfig::from_toml(&std::fs::read_to_string(path).unwrap()).unwrap()
        }
        None => plahx::PlahxConfig::default(),
    };
    let g = ground(&task);
    let mut r = plahx::run(&g, &config, &plahx::RunLimits::default()).unwrap();
    r.archive.iter_mut().for_each(|a| a.plan.clear());
    r.plan = None;
    println!("{}", serde_json::to_string_pretty(&r).unwrap());
}
