//! `plahx sweep` and `plahx report` as a user runs them: a spec over generated paper
//! instances on a real single-machine cluster of two workers, a rerun that skips what is
//! done, a report over the results, and bad specs.

use super::common::{code, json, run, skip, write};
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::Path;

const SPEC: &str = r#"
title = "test sweep"
planners = ["plahx", "astar"]
seeds = [0, 1]
time_limit = 20
[[generate]]
domain = "blocks"
count = 2
seed = 5
[grid]
population = [2, 4]
"#;

fn lines(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("results.jsonl"))
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn sweep(spec: &Path, out: &Path) -> std::process::Output {
    run(&[
        "sweep",
        "--spec",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--workers",
        "2",
        "--json",
    ])
}

#[test]
fn a_sweep_on_two_workers_resumes_and_reports() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "spec.toml", SPEC);
    let out = dir.path().join("out");
    let first = sweep(&spec, &out);
    assert_eq!(
        code(&first),
        0,
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let summary = json(&first);
    // 2 instances × (2 N_pop × 2 seeds plahx + 1 astar)
    assert_eq!(summary["jobs"], 10);
    assert_eq!(summary["ran"], 10);
    assert_eq!(summary["workers"], 2);
    let results = lines(&out);
    assert_eq!(results.len(), 10);
    let ids: BTreeSet<&str> = results.iter().map(|r| r["job"].as_str().unwrap()).collect();
    assert_eq!(ids.len(), 10, "job ids are distinct");
    for r in &results {
        for key in [
            "instance",
            "planner",
            "params",
            "status",
            "expansions",
            "seconds",
            "cpu_seconds",
            "worker",
        ] {
            assert!(r.get(key).is_some(), "{key} missing in {r}");
        }
        assert_eq!(r["status"], "solved", "{r}");
        assert!(r["length"].as_u64().unwrap() > 0);
        // One worker, or both for a job spread over them (the last jobs of a sweep, when no
        // other job waits).
        let names: Vec<&str> = r["worker"].as_str().unwrap().split(',').collect();
        assert!(names.iter().all(|w| ["w1", "w2"].contains(w)), "{r}");
        let want = if r["planner"] == "astar" {
            "search"
        } else {
            "population"
        };
        assert!(
            r["source"] == want || r["source"] == "polish" || r["source"] == "fallback",
            "{r}"
        );
    }
    let workers: BTreeSet<&str> = results
        .iter()
        .flat_map(|r| r["worker"].as_str().unwrap().split(','))
        .collect();
    assert_eq!(workers.len(), 2, "both workers ran jobs: {workers:?}");

    // Drop one finished line and leave a torn one, as a killed sweep would.
    let text = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    let mut kept: Vec<&str> = text.lines().collect();
    let dropped: Value = serde_json::from_str(kept.remove(3)).unwrap();
    let torn = format!("{}\n{{\"job\":\"s0", kept.join("\n"));
    std::fs::write(out.join("results.jsonl"), torn).unwrap();
    let second = sweep(&spec, &out);
    assert_eq!(
        code(&second),
        0,
        "{}",
        String::from_utf8_lossy(&second.stderr)
    );
    let summary = json(&second);
    assert_eq!(summary["skipped"], 9);
    assert_eq!(summary["ran"], 1);
    let again = lines(&out);
    assert_eq!(
        again.len(),
        10,
        "the torn line is cut off, the dropped job is back"
    );
    let last = again.last().unwrap();
    assert_eq!(last["job"], dropped["job"], "the same job, the same id");
    assert_eq!(last["length"], dropped["length"]);

    let report = run(&["report", out.to_str().unwrap(), "--json"]);
    assert_eq!(
        code(&report),
        0,
        "{}",
        String::from_utf8_lossy(&report.stderr)
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.starts_with("# test sweep"), "{md}");
    assert!(
        md.contains("| paper/blocks | N_pop = 2 | N_pop = 4 |")
            || md.contains("N_pop = 2 | N_pop = 4"),
        "{md}"
    );
    for f in ["fig-population.png", "fig-planners.png"] {
        let bytes = std::fs::read(out.join(f)).unwrap();
        assert_eq!(&bytes[..4], b"\x89PNG", "{f} is a PNG");
    }
    let svg = std::fs::read_to_string(out.join("fig-population.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("paper/blocks"));
    let csv = std::fs::read_to_string(out.join("by-population.csv")).unwrap();
    // header + one group × two values × six metrics
    assert_eq!(csv.lines().count(), 1 + 2 * 6, "{csv}");
    let v = json(&report);
    assert_eq!(v["jobs"], 10, "the report counts each job once");
}

#[test]
fn bad_specs_name_the_field_and_position() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cases = [
        ("planners = [\"astar\"]\nseeds = [0]\ntime_limt = 3\n", "time_limt"),
        ("planners = [\"plahx\"]\n[grid]\npopulation = [2, \"many\"]\n", "grid.population[1]"),
        ("planners = [\"lama\"]\n", "unknown planner `lama`"),
        ("planners = [\"astar\"]\nproblems = [{ domain = \"nope.pddl\", problems = \"*.pddl\" }]\n", "nope.pddl"),
    ];
    for (text, needle) in cases {
        let spec = write(dir.path(), "bad.toml", text);
        let o = run(&[
            "sweep",
            "--spec",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--workers",
            "1",
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(code(&o), 2, "{text}: {err}");
        assert!(err.contains(needle), "{text}: {err}");
    }
}

#[test]
fn fast_downward_jobs_run_on_workers_and_are_validated() {
    if super::common::shared_dir().is_none() && std::env::var_os("FAST_DOWNWARD").is_none() {
        return skip("no Fast Downward ($FAST_DOWNWARD or ../shared's venv)");
    }
    let probe = std::process::Command::new("python3")
        .args(["-c", "import up_fast_downward"])
        .output()
        .is_ok_and(|o| o.status.success());
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "fd.toml",
        "planners = [\"fd-lama-first\"]\ntime_limit = 30\n[[generate]]\ndomain = \"grippers\"\ncount = 1\nseed = 2\n",
    );
    let out = dir.path().join("out");
    let o = run(&[
        "sweep",
        "--spec",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--workers",
        "1",
        "--json",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    if code(&o) == 2 && err.contains("Fast Downward was not found") && !probe {
        return skip("Fast Downward is not installed here");
    }
    assert_eq!(code(&o), 0, "{err}");
    let r = &lines(&out)[0];
    assert_eq!(r["status"], "solved", "{r}");
    assert_eq!(r["source"], "fast-downward");
    assert!(r["length"].as_u64().unwrap() > 0);
    assert!(
        r["expansions"].as_u64().unwrap() > 0,
        "read from Fast Downward's log: {r}"
    );
    assert!(
        r["cpu_seconds"].as_f64().unwrap() > 0.0,
        "Fast Downward's processes are counted: {r}"
    );
}
