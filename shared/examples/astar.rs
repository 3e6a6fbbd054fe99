//! Runs A* + hFF on one task and prints the search statistics: a profiling aid that builds
//! only the core crate (`cargo run -p plahx-core --release --example astar -- DOMAIN PROBLEM`).

use plahx_core::{ground::ground, heuristic::HeuristicKind, pddl::load_task, search};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: astar DOMAIN PROBLEM [ff|add|max|goalcount|blind]");
        std::process::exit(2);
    }
    let (task, _) = load_task(&args[1], &args[2]).unwrap_or_else(|d| {
        eprintln!("{d}");
        std::process::exit(2)
    });
    let kind: HeuristicKind = args
        .get(3)
        .map_or(Ok(HeuristicKind::Ff), |s| s.parse())
        .unwrap();
    let g = ground(&task);
    let view = search::SearchTask::new(&g);
    let mut h = kind.build(&view);
    let r = search::astar(&view, h.as_mut(), &search::SearchOptions::default());
    println!(
        "{} |A|={} |F|={} length={:?} expanded={} evaluated={} search_s={:.4}",
        args[2].rsplit('/').next().unwrap_or(""),
        g.stats.actions,
        g.stats.facts,
        r.plan().map(|p| p.len()),
        r.stats.expanded,
        r.stats.evaluated,
        r.stats.seconds
    );
}
