//! Mutex pruning on IPC instances from `../shared` (skipped with a printed reason when absent):
//! optimal plan costs found by A* with LM-cut are the same with and without the pruning, and
//! blocks loses exactly the stacking of each block onto itself and its unstacking, as Fast
//! Downward's translator does.

use crate::common::{self, code, json, run};
use std::path::{Path, PathBuf};

/// Small instances of every IPC folder: A* with LM-cut solves each in well under a second
/// in a debug build.
const SAMPLE: &[(&str, &str)] = &[
    ("blocks", "probBLOCKS-4-0"),
    ("blocks", "probBLOCKS-5-1"),
    ("depot", "p01"),
    ("gripper", "prob01"),
    ("logistics00", "probLOGISTICS-4-0"),
    ("logistics98", "prob31"),
    ("miconic", "s3-0"),
    ("hanoi", "pfile3"),
];

fn files(shared: &Path, folder: &str, problem: &str) -> (PathBuf, PathBuf) {
    let fd = shared
        .join("benchmarks/ipc/downward-benchmarks")
        .join(folder);
    let dir = if fd.is_dir() {
        fd
    } else {
        shared
            .join("benchmarks/ipc/classical-domains/classical")
            .join(folder)
    };
    (dir.join("domain.pddl"), dir.join(format!("{problem}.pddl")))
}

fn plan(domain: &Path, problem: &Path, extra: &[&str]) -> serde_json::Value {
    let (d, p) = (domain.to_str().unwrap(), problem.to_str().unwrap());
    let mut args = vec![
        "plan",
        "-d",
        d,
        "-p",
        p,
        "--planner",
        "astar",
        "--heuristic",
        "lmcut",
        "--json",
    ];
    args.extend_from_slice(extra);
    let out = run(&args);
    assert_eq!(code(&out), 0, "{p} {extra:?}: {}", common::stderr(&out));
    json(&out)
}

fn ground(domain: &Path, problem: &Path, extra: &[&str]) -> serde_json::Value {
    let (d, p) = (domain.to_str().unwrap(), problem.to_str().unwrap());
    let mut args = vec!["ground", "-d", d, "-p", p, "--json"];
    args.extend_from_slice(extra);
    let out = run(&args);
    assert_eq!(code(&out), 0, "{p}: {}", common::stderr(&out));
    json(&out)
}

#[test]
fn pruning_keeps_optimal_costs_on_ipc_instances() {
    let Some(shared) = common::shared_dir() else {
        common::skip("../shared is absent: no IPC instances to compare pruned and unpruned on");
        return;
    };
    for (folder, problem) in SAMPLE {
        let (d, p) = files(&shared, folder, problem);
        if !p.is_file() {
            common::skip(&format!("{} is missing", p.display()));
            continue;
        }
        let with = plan(&d, &p, &[]);
        let without = plan(&d, &p, &["--no-mutex-pruning"]);
        assert_eq!(with["status"], "solved", "{folder}/{problem}: {with}");
        assert_eq!(
            with["cost"], without["cost"],
            "{folder}/{problem}: mutex pruning changed the optimal cost"
        );
        let (kept, all) = (
            with["ground_actions"].as_u64().unwrap(),
            without["ground_actions"].as_u64().unwrap(),
        );
        assert!(kept <= all, "{folder}/{problem}: {kept} > {all}");
        eprintln!(
            "{folder}/{problem}: cost {}, |A| {all} -> {kept}",
            with["cost"]
        );
    }
}

#[test]
fn blocks_loses_exactly_the_self_stacking_actions() {
    let Some(shared) = common::shared_dir() else {
        common::skip("../shared is absent: no IPC blocks instances");
        return;
    };
    for problem in ["probBLOCKS-4-0", "probBLOCKS-10-0", "probBLOCKS-11-0"] {
        let (d, p) = files(&shared, "blocks", problem);
        if !p.is_file() {
            common::skip(&format!("{} is missing", p.display()));
            continue;
        }
        let with = ground(&d, &p, &[]);
        let without = ground(&d, &p, &["--no-mutex-pruning"]);
        let blocks = without["objects"].as_u64().unwrap();
        // (stack x x) and (unstack x x) per block, and the fact (on x x).
        assert_eq!(with["mutex_actions_removed"].as_u64(), Some(2 * blocks));
        assert_eq!(
            without["actions"].as_u64().unwrap() - with["actions"].as_u64().unwrap(),
            2 * blocks,
            "{problem}"
        );
        assert_eq!(
            without["facts"].as_u64().unwrap() - with["facts"].as_u64().unwrap(),
            blocks,
            "{problem}"
        );
        assert_eq!(without["mutex_groups"].as_u64(), Some(0));
        // One hand group, and two per block (what is on it, what it is on).
        assert_eq!(with["mutex_groups"].as_u64(), Some(1 + 2 * blocks));
    }
}
