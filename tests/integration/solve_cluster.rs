//! `plahx solve --cluster`: a task in words handed to a real coordinator, which translates it
//! with its own backend (the oracle here: the embedded default cannot translate, see
//! translate.rs) and plans it on two real worker processes. The plan is checked by `plahx
//! validate` on the benchmark's *ground-truth* problem, and against the in-process `plahx
//! solve` of the same text and configuration.

use crate::cluster::{submitted_jobs, TestCluster};
use crate::common::{self, code, json, stderr, write};
use crate::translate::{instance, valid_on_ground_truth};
use plahx_domains::Domain;
use std::path::Path;

const EXIT_INPUT_ERROR: i32 = 2;

/// Enough islands for both workers; the seed makes the run repeatable.
const CONFIG: &str = "population = 16\nislands = 4\nmigrate_every = 2\nseed = 3\n";

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn solve_on_the_cluster_translates_there_and_plans_on_both_workers() {
    let c = TestCluster::start_with(2, "grpc", None, &["--llm", "oracle", "--no-cache"]);
    let dir = c.dir.path();
    let d = Domain::Blocks;
    let inst = instance(d);
    let task = write(dir, "task.txt", &inst.task.file_text());
    let config = write(dir, "plahx.toml", CONFIG);

    let solve_there = || {
        c.plahx(&[
            "solve",
            "--domain",
            "blocks",
            "--json",
            "--config",
            s(&config),
            "--task-file",
            s(&task),
            "--cluster",
            &c.url,
        ])
    };
    let o = solve_there();
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let cluster = json(&o);
    assert_eq!(cluster["status"], "success", "{cluster}");
    assert_eq!(
        cluster["cluster"]["workers"], 2,
        "both workers ran islands: {cluster}"
    );
    assert_eq!(
        cluster["plan_jobs"].as_array().map(Vec::len),
        Some(1),
        "one checked Z, one plan job: {cluster}"
    );
    valid_on_ground_truth(d, &inst, &cluster, dir);

    // The same text and configuration in one process: the same Z and the same plan.
    let local = common::plahx()
        .env("PLAHX_CACHE_DIR", dir.join("cache"))
        .args(["solve", "--domain", "blocks", "--llm", "oracle", "--json"])
        .args(["--config", s(&config), "--task-file", s(&task)])
        .output()
        .unwrap();
    assert_eq!(code(&local), 0, "{}", stderr(&local));
    let local = json(&local);
    assert_eq!(cluster["z"], local["z"]);
    assert_eq!(cluster["plan"], local["plan"]);

    // Asked again, the coordinator plans nothing new: the journal has the Z's plan.
    let again = solve_there();
    assert_eq!(code(&again), 0, "{}", stderr(&again));
    assert_eq!(json(&again)["plan"], cluster["plan"]);
    let (submitted, journal) = submitted_jobs(dir);
    assert_eq!(
        submitted, 1,
        "the second solve reused the journaled plan:\n{journal}"
    );
}

#[test]
fn solve_on_the_cluster_reports_bad_input_and_refuses_model_flags() {
    let c = TestCluster::start_with(1, "grpc", None, &["--llm", "oracle", "--no-cache"]);
    let solve = |extra: &[&str]| {
        let mut args = vec!["solve", "--domain", "blocks", "--cluster", &c.url];
        args.extend_from_slice(extra);
        c.plahx(&args)
    };

    // The model is the coordinator's: a client naming one is told where it belongs.
    let o = solve(&["--llm", "openai", "Stack b1 on b2."]);
    assert_eq!(code(&o), EXIT_INPUT_ERROR, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--llm") && stderr(&o).contains("plahx coordinator"),
        "{}",
        stderr(&o)
    );

    // An empty text is refused by the coordinator as bad input.
    let o = solve(&["--", "   "]);
    assert_eq!(code(&o), EXIT_INPUT_ERROR, "{}", stderr(&o));
    assert!(stderr(&o).contains("empty"), "{}", stderr(&o));

    // Words the oracle cannot read: its reason comes back, and nothing is planned.
    let o = solve(&[
        "--json",
        "Please sing me a song about the sea. It should rhyme.",
    ]);
    assert_ne!(code(&o), 0, "{}", stderr(&o));
    let said = format!("{}{}", stderr(&o), String::from_utf8_lossy(&o.stdout));
    assert!(said.contains("cannot read this task"), "{said}");
}

#[test]
fn single_machine_cluster_passes_solves_model_flags_to_its_coordinator() {
    let tmp = tempfile::tempdir().unwrap();
    let d = Domain::Hanoi;
    let inst = instance(d);
    let task = write(tmp.path(), "task.txt", &inst.task.file_text());
    let o = common::plahx()
        .args([
            "cluster",
            "--workers",
            "2",
            "--",
            "solve",
            "--domain",
            "hanoi",
        ])
        .args([
            "--llm",
            "oracle",
            "--no-cache",
            "--json",
            "--task-file",
            s(&task),
        ])
        .output()
        .unwrap();
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let r = json(&o);
    assert_eq!(r["status"], "success", "{r}");
    assert_eq!(r["cluster"]["workers"], 2, "{r}");
    valid_on_ground_truth(d, &inst, &r, tmp.path());
}
