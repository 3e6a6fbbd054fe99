//! `plahx plan --planner plahx` as a user runs it: the report, seeds, config files, the
//! ablation switches, islands and threads, and the sensitivity sweep.

use crate::common::{self, code, json, plan_args, run, stderr, write};
use serde_json::Value;

fn s(p: &std::path::Path) -> &str {
    p.to_str().unwrap()
}

/// A corridor of `n` cells: the only plan uses `n − 1` distinct steps, so random subspaces
/// rarely hold it and the pure method fails in one generation.
fn corridor(dir: &std::path::Path, n: usize) -> (std::path::PathBuf, std::path::PathBuf) {
    let d = write(
        dir,
        "line.pddl",
        "(define (domain line) (:predicates (at ?x) (next ?x ?y))
           (:action step :parameters (?x ?y) :precondition (and (at ?x) (next ?x ?y))
              :effect (and (at ?y) (not (at ?x)))))",
    );
    let cells: Vec<String> = (0..n).map(|i| format!("c{i}")).collect();
    let links: Vec<String> = (0..n - 1)
        .map(|i| format!("(next c{i} c{0}) (next c{0} c{i})", i + 1))
        .collect();
    let p = write(
        dir,
        "line-p.pddl",
        &format!(
            "(define (problem p) (:domain line) (:objects {}) (:init (at c0) {}) (:goal (at c{})))",
            cells.join(" "),
            links.join(" "),
            n - 1
        ),
    );
    (d, p)
}

/// The report without the fields that measure time.
fn untimed(mut v: Value) -> Value {
    for k in ["search_seconds", "total_seconds", "grounding_seconds"] {
        v[k] = Value::Null;
    }
    let p = &mut v["plahx"];
    p["cpu_seconds"] = Value::Null;
    p["seconds"] = Value::Null;
    for a in p["archive"].as_array_mut().unwrap() {
        a["seconds"] = Value::Null;
    }
    for b in p["f_global"].as_array_mut().unwrap() {
        b["seconds"] = Value::Null;
    }
    v["search"]["seconds"] = Value::Null;
    v
}

#[test]
fn plahx_is_the_default_and_reports_the_papers_metrics() {
    let (d, p) = common::example_blocksworld();
    let out = run(&["plan", "-d", s(&d), "-p", s(&p), "--json"]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let v = json(&out);
    assert_eq!(v["status"], "solved");
    let r = &v["plahx"];
    for key in [
        "ground_actions",
        "critical_actions",
        "subspace_mean",
        "subspace_max",
        "effective_space_mean",
        "pscr",
        "generations",
        "local_searches",
        "expansions",
        "archive_size",
        "f_global",
        "source",
        "cpu_seconds",
        "stop_reason",
    ] {
        assert!(!r[key].is_null(), "plahx.{key} missing in {r}");
    }
    let actions = r["ground_actions"].as_f64().unwrap();
    let pscr = actions / (r["population"].as_f64().unwrap() * r["subspace_max"].as_f64().unwrap());
    assert!(
        (r["pscr"].as_f64().unwrap() - pscr).abs() < 1e-9,
        "PSCR follows its definition"
    );
    assert!(r["subspace_max"].as_f64().unwrap() <= actions);
    assert_eq!(
        r["f_global"].as_array().unwrap().last().unwrap()["value"],
        v["length"]
    );
    // The human summary names the source of the plan.
    let out = run(&["plan", "-d", s(&d), "-p", s(&p)]);
    assert!(
        stderr(&out).contains("plahx: plan from"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn a_seed_fixes_the_run() {
    let (d, p) = common::example_blocksworld();
    let once = |threads: &str| {
        let out = run(&plan_args(
            &d,
            &p,
            &["--seed", "7", "--threads", threads, "--json"],
        ));
        assert_eq!(code(&out), 0, "{}", stderr(&out));
        untimed(json(&out))
    };
    let a = once("1");
    assert_eq!(a, once("1"), "same seed, same plan and statistics");
    assert_eq!(
        a,
        once("2"),
        "per-generation bounds make threads irrelevant"
    );
}

#[test]
fn config_files_and_flags_set_the_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let (d, p) = common::example_blocksworld();
    let cfg = write(
        dir.path(),
        "plahx.toml",
        "population = 6\ngenerations = 7\nmax_subspace = 5\n",
    );
    let out = run(&plan_args(&d, &p, &["--config", s(&cfg), "--json"]));
    assert!(matches!(code(&out), 0 | 12), "{}", stderr(&out));
    let r = &json(&out)["plahx"];
    assert_eq!(r["population"], 6);
    assert!(r["generations"].as_u64().unwrap() <= 7);
    assert!(r["genome_length_max"].as_u64().unwrap() <= 5);
    // A flag beats the file.
    let out = run(&plan_args(
        &d,
        &p,
        &["--config", s(&cfg), "--pop", "3", "--json"],
    ));
    assert_eq!(json(&out)["plahx"]["population"], 3);
    // Mistakes name the key.
    let bad = write(dir.path(), "bad.toml", "populaton = 6\n");
    let out = run(&["plan", "-d", s(&d), "-p", s(&p), "--config", s(&bad)]);
    assert_eq!(code(&out), 2);
    assert!(
        stderr(&out).contains("populaton") && stderr(&out).contains("bad.toml"),
        "{}",
        stderr(&out)
    );
    let out = run(&["plan", "-d", s(&d), "-p", s(&p), "--islands", "50"]);
    assert_eq!(code(&out), 2);
    assert!(stderr(&out).contains("islands"), "{}", stderr(&out));
}

#[test]
fn no_fallback_measures_the_pure_method() {
    let dir = tempfile::tempdir().unwrap();
    let (d, p) = corridor(dir.path(), 14);
    // The paper's method (random genomes, no guidance) in one generation.
    let pure = run(&plan_args(
        &d,
        &p,
        &["--paper", "--generations", "1", "--no-fallback", "--json"],
    ));
    assert_eq!(code(&pure), 12, "{}", stderr(&pure));
    let v = json(&pure);
    assert_eq!(v["status"], "no_plan");
    assert_eq!(v["plahx"]["fallback_used"], false);
    let full = run(&plan_args(
        &d,
        &p,
        &[
            // The same search with the fallback on (`--paper` turns it off).
            "--seeding",
            "random",
            "--variation",
            "paper",
            "--local-search",
            "astar",
            "--effort",
            "fixed",
            "--generations",
            "1",
            "--json",
        ],
    ));
    assert_eq!(code(&full), 0, "{}", stderr(&full));
    let v = json(&full);
    assert_eq!(v["plahx"]["source"]["kind"], "fallback");
    assert_eq!(v["length"], 13);
}

#[test]
fn no_conflicts_keeps_every_weight_at_one() {
    let (d, p) = common::example_blocksworld();
    let with = json(&run(&plan_args(&d, &p, &["--generations", "10", "--json"])));
    let without = json(&run(&plan_args(
        &d,
        &p,
        &["--generations", "10", "--no-conflicts", "--json"],
    )));
    assert!(with["plahx"]["conflicted_pairs"].as_u64().unwrap() > 0);
    assert_eq!(without["plahx"]["conflicted_pairs"], 0);
}

#[test]
fn islands_run_with_migration() {
    let (d, p) = common::example_blocksworld();
    let out = run(&plan_args(
        &d,
        &p,
        &[
            "--islands",
            "4",
            "--migrate-every",
            "2",
            "--migrants",
            "2",
            "--threads",
            "2",
            "--json",
        ],
    ));
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let v = json(&out);
    assert_eq!(v["plahx"]["islands"], 4);
    // Every plan printed passes the validator: check it independently of the planner.
    let dir = tempfile::tempdir().unwrap();
    let plan: Vec<String> = v["plan"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap().to_string())
        .collect();
    let f = write(dir.path(), "plan.txt", &plan.join("\n"));
    let check = run(&["validate", "-d", s(&d), "-p", s(&p), "--plan", s(&f)]);
    assert_eq!(
        code(&check),
        0,
        "{}",
        String::from_utf8_lossy(&check.stdout)
    );
}

#[test]
fn the_sweep_writes_tables_and_a_figure() {
    let dir = tempfile::tempdir().unwrap();
    let bench = dir.path().join("rearrangement");
    let gen = run(&[
        "bench",
        "generate",
        "--domain",
        "rearrangement",
        "--count",
        "3",
        "--seed",
        "2",
        "--out",
        s(&bench),
    ]);
    assert_eq!(code(&gen), 0, "{}", stderr(&gen));
    let out_dir = dir.path().join("sweep");
    let out = run(&[
        "bench",
        "sweep",
        "--bench",
        s(&bench),
        "--instances",
        "3",
        "--pop",
        "1,3",
        "--max-subspace",
        "5,7",
        "--jobs",
        "2",
        "--out",
        s(&out_dir),
        "--json",
    ]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let cells: Vec<Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(cells.len(), 4, "one cell per (N_pop, l_max)");
    for c in &cells {
        assert_eq!(c["runs"], 3);
        let rate = c["success_rate"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&rate));
        assert_eq!(c["solved"].as_f64().unwrap() / 3.0, rate);
    }
    let svg = std::fs::read_to_string(out_dir.join("fig-population.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("N_pop"));
    let svg = std::fs::read_to_string(out_dir.join("fig-max_subspace.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("l_max"));
    assert_eq!(
        std::fs::read_to_string(out_dir.join("sweep.jsonl"))
            .unwrap()
            .lines()
            .count(),
        4
    );
}
