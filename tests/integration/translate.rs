//! The translation stage through the binary: `plahx translate`, `plahx solve` and `plahx model`.
//!
//! Tasks are drawn from the benchmark generator (`plahx_domains::generate::candidate`), so each
//! comes with its ground-truth Z and problem. The oracle backend runs every paper domain end to
//! end, and each printed plan is checked again by `plahx validate` on the *ground-truth*
//! problem. The embedded default (SmolLM2-135M) runs once, with a small prompt and token cap:
//! it cannot translate, and the test holds it to reporting that honestly. Every run uses a
//! temporary cache directory, so nothing is written to the user's cache.

use crate::common::{self, code, json};
use plahx_core::abstraction::Abstraction;
use plahx_domains::generate::{candidate, Instance};
use plahx_domains::Domain;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Exit code of a failed translation (see `plahx solve --help`).
const EXIT_TRANSLATION_FAILED: i32 = 3;
/// Exit code of bad input.
const EXIT_INPUT_ERROR: i32 = 2;

/// The first accepted benchmark instance of `domain` (seed 0).
pub(crate) fn instance(domain: Domain) -> Instance {
    (0..200)
        .find_map(|k| candidate(domain, 0, k).expect("the generator is consistent"))
        .expect("an instance among the first 200 candidates")
}

/// `plahx` with its cache in `cache` (models, completions).
fn plahx_in(cache: &Path) -> Command {
    let mut c = common::plahx();
    c.env("PLAHX_CACHE_DIR", cache);
    c
}

/// Z with its objects and facts sorted: the oracle lists facts in its own order.
fn canonical(z: &Abstraction) -> Vec<Vec<String>> {
    let sorted = |items: Vec<String>| {
        let mut v = items;
        v.sort();
        v
    };
    vec![
        sorted(z.objects.iter().map(|o| format!("{o:?}")).collect()),
        sorted(z.init.iter().map(|l| format!("{l:?}")).collect()),
        sorted(z.goal.iter().map(|l| format!("{l:?}")).collect()),
    ]
}

/// llama.cpp's worker threads spin while they wait for each other: two embedded runs side by
/// side on 2 cores slow each other many times over, so the tests that load the model take turns.
fn model_turn() -> std::sync::MutexGuard<'static, ()> {
    static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());
    TURN.lock().unwrap_or_else(|e| e.into_inner())
}

/// The action strings of a JSON report's `plan`.
fn plan_of(report: &serde_json::Value) -> Vec<&str> {
    report["plan"]
        .as_array()
        .expect("plan")
        .iter()
        .map(|a| a.as_str().expect("action string"))
        .collect()
}

/// Checks `report`'s plan with `plahx validate` on the ground-truth problem of `inst`.
pub(crate) fn valid_on_ground_truth(
    d: Domain,
    inst: &Instance,
    report: &serde_json::Value,
    dir: &Path,
) {
    let plan = plan_of(report);
    assert!(!plan.is_empty(), "{d}: {report}");
    let domain = common::write(dir, &format!("{d}-domain.pddl"), d.pddl());
    let problem = common::write(dir, &format!("{d}-problem.pddl"), &inst.problem);
    let plan_file = common::write(dir, &format!("{d}.plan"), &plan.join("\n"));
    let v = common::plahx()
        .arg("validate")
        .arg("-d")
        .arg(&domain)
        .arg("-p")
        .arg(&problem)
        .arg("--plan")
        .arg(&plan_file)
        .output()
        .unwrap();
    assert_eq!(
        code(&v),
        0,
        "{d}: ground truth rejects the plan: {}",
        stderr(&v)
    );
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn oracle_translates_and_solves_every_paper_domain_with_a_validated_plan() {
    let tmp = tempfile::tempdir().unwrap();
    for d in Domain::ALL {
        let inst = instance(d);
        let task = common::write(tmp.path(), &format!("{d}.txt"), &inst.task.file_text());

        // The first stage alone: Z, checked, and equal to the ground truth.
        let o = plahx_in(tmp.path())
            .args([
                "translate",
                "--domain",
                d.name(),
                "--llm",
                "oracle",
                "--json",
            ])
            .arg("--task-file")
            .arg(&task)
            .output()
            .unwrap();
        assert_eq!(code(&o), 0, "{d}: {}", stderr(&o));
        let t = json(&o);
        assert!(t["failure"].is_null(), "{d}: {t}");
        let z: Abstraction = serde_json::from_value(t["z"].clone()).expect("z");
        assert_eq!(
            canonical(&z),
            canonical(&inst.abstraction),
            "{d}: the oracle's Z is the benchmark's (up to fact order)"
        );

        // Both stages: a plan, which must also pass on the ground-truth problem.
        let o = plahx_in(tmp.path())
            .args(["solve", "--domain", d.name(), "--llm", "oracle", "--json"])
            .arg("--task-file")
            .arg(&task)
            .output()
            .unwrap();
        assert_eq!(code(&o), 0, "{d}: {}", stderr(&o));
        let r = json(&o);
        assert_eq!(r["status"], "success", "{d}: {r}");
        assert!(r["error_class"].is_null(), "{d}: {r}");
        let plan = plan_of(&r);
        assert!(!plan.is_empty(), "{d}: {r}");
        assert!(
            plan.len() >= inst.measures.optimal_length,
            "{d}: shorter than optimal"
        );
        for key in ["translate_s", "plan_s", "total_s"] {
            assert!(r["times"][key].as_f64().is_some(), "{d}: times.{key}: {r}");
        }
        assert_eq!(
            r["z"].as_str().map(str::trim),
            Some(z.to_string().trim()),
            "{d}: solve prints the Z translate printed"
        );

        valid_on_ground_truth(d, &inst, &r, tmp.path());
    }
}

#[test]
fn solve_prints_a_plain_plan_and_translate_prints_z_without_json() {
    let tmp = tempfile::tempdir().unwrap();
    let inst = instance(Domain::Hanoi);
    let text = inst.task.file_text();
    let o = plahx_in(tmp.path())
        .args(["solve", "--domain", "hanoi", "--llm", "oracle", &text])
        .output()
        .unwrap();
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.lines().any(|l| l.starts_with('('))
            && out
                .lines()
                .all(|l| l.starts_with('(') || l.starts_with(';')),
        "stdout is the plan, one action a line (and `;` comments):\n{out}"
    );
    assert!(
        stderr(&o).contains("solved: plan of length"),
        "{}",
        stderr(&o)
    );

    let o = plahx_in(tmp.path())
        .args(["translate", "--domain", "hanoi", "--llm", "oracle", &text])
        .output()
        .unwrap();
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("(:objects"));
    assert!(stderr(&o).contains("checked"), "{}", stderr(&o));
}

/// A goal that already holds gives an empty plan, which stands, with a warning in both forms
/// of the report; a plan with steps has none.
#[test]
fn solve_warns_when_the_goal_already_holds() {
    let tmp = tempfile::tempdir().unwrap();
    let tower = |b2_at: &str| {
        format!(
            "[Goal] Build a tower of the 2 violet blocks with b1 at the bottom.\n[Initial State] \
             I have 2 violet blocks (b1, b2). Block b1 is on the table. Block b2 is on {b2_at}. \
             The arm is empty."
        )
    };
    let solve = |text: &str, json_flag: bool| {
        let mut c = plahx_in(tmp.path());
        c.args(["solve", "--domain", "blocks", "--llm", "oracle", text]);
        if json_flag {
            c.arg("--json");
        }
        c.output().unwrap()
    };
    let built = tower("block b1");
    let o = solve(&built, false);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: the goal already holds"),
        "{}",
        stderr(&o)
    );
    let o = solve(&built, true);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let r = json(&o);
    assert_eq!(r["status"], "success");
    assert_eq!(r["plan"].as_array().map(Vec::len), Some(0));
    assert_eq!(r["warnings"].as_array().map(Vec::len), Some(1), "{r}");

    let o = solve(&tower("the table"), true);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let r = json(&o);
    assert!(!r["plan"].as_array().unwrap().is_empty());
    assert_eq!(r["warnings"], serde_json::json!([]));
}

#[test]
fn empty_and_absurd_task_texts_get_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: [(&str, &str); 4] = [
        ("", "empty"),
        ("   \n\t ", "empty"),
        ("!!! ??? 42", "no words"),
        ("[Goal] Stack b1\u{7}.", "control character"),
    ];
    for (text, why) in cases {
        for cmd in ["solve", "translate"] {
            let o = plahx_in(tmp.path())
                .args([cmd, "--domain", "blocks", "--llm", "oracle", "--", text])
                .output()
                .unwrap();
            assert_eq!(code(&o), EXIT_INPUT_ERROR, "{cmd} {text:?}: {}", stderr(&o));
            assert!(stderr(&o).contains(why), "{cmd} {text:?}: {}", stderr(&o));
            assert!(o.stdout.is_empty(), "{cmd} {text:?}");
        }
    }
    // Words, but not a task the oracle can read: refused with the reader's reason.
    let o = plahx_in(tmp.path())
        .args(["solve", "--domain", "blocks", "--llm", "oracle"])
        .arg("Please sing me a song about the sea. It should rhyme.")
        .output()
        .unwrap();
    assert_ne!(code(&o), 0);
    assert!(
        stderr(&o).contains("cannot read this task"),
        "{}",
        stderr(&o)
    );
    // An unknown domain name is an input error naming the choices.
    let o = plahx_in(tmp.path())
        .args([
            "solve",
            "--domain",
            "sokoban",
            "--llm",
            "oracle",
            "Push the box.",
        ])
        .output()
        .unwrap();
    assert_eq!(code(&o), EXIT_INPUT_ERROR, "{}", stderr(&o));
    assert!(stderr(&o).contains("blocks"), "{}", stderr(&o));
}

#[test]
fn model_path_prints_the_cached_location_and_says_when_it_is_missing() {
    let tmp = tempfile::tempdir().unwrap();
    let o = plahx_in(tmp.path())
        .args(["model", "path"])
        .output()
        .unwrap();
    let printed = PathBuf::from(String::from_utf8_lossy(&o.stdout).trim());
    assert!(
        printed.starts_with(tmp.path().join("models")),
        "{printed:?}"
    );
    assert_eq!(printed.extension().and_then(|e| e.to_str()), Some("gguf"));
    assert_eq!(code(&o), 1, "missing model: {}", stderr(&o));
    assert!(stderr(&o).contains("plahx model fetch"), "{}", stderr(&o));

    // Once a file is there, the same path and exit 0 (the path is where fetch would put it;
    // `model path` does not verify the file, `fetch` does).
    std::fs::create_dir_all(printed.parent().unwrap()).unwrap();
    std::fs::write(&printed, b"GGUF").unwrap();
    let o = plahx_in(tmp.path())
        .args(["model", "path"])
        .output()
        .unwrap();
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(
        PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()),
        printed
    );
    let o = plahx_in(tmp.path())
        .args(["model", "list"])
        .output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&o.stdout).contains(printed.to_str().unwrap()),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}

/// The default model as `plahx model fetch` caches it (the user's cache, not a temporary
/// one), when the binary has the embedded backend; otherwise the skip is printed.
fn embedded_model() -> Option<PathBuf> {
    if !cfg!(feature = "embedded") {
        common::skip("built without the `embedded` feature");
        return None;
    }
    let o = common::run(&["model", "path"]);
    let p = PathBuf::from(String::from_utf8_lossy(&o.stdout).trim());
    if !p.is_file() {
        common::skip("the default model is not fetched (run `plahx model fetch`)");
        return None;
    }
    Some(p)
}

/// `count` generated Blocks instances in `dir`/bench-blocks.
fn generated_blocks(dir: &Path, count: usize) -> PathBuf {
    let bench = dir.join("bench-blocks");
    let o = plahx_in(dir)
        .args(["bench", "generate", "--domain", "blocks", "--count"])
        .arg(count.to_string())
        .arg("--out")
        .arg(&bench)
        .output()
        .unwrap();
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    bench
}

#[test]
fn solve_with_the_small_embedded_default_reports_its_failure_class() {
    let Some(model) = embedded_model() else {
        return;
    };
    let _turn = model_turn();
    let tmp = tempfile::tempdir().unwrap();
    let inst = instance(Domain::Blocks);
    // Small on purpose: one demonstration and a 64-token cap keep this to seconds. The
    // wall-clock cap is out of reach, because what is asserted is the outcome, not the time,
    // and the other tests load the machine.
    let o = plahx_in(tmp.path())
        .args(["solve", "--domain", "blocks", "--json", "--no-cache"])
        .args(["--shots", "1", "--max-tokens", "64", "--context", "2048"])
        .args(["--llm-timeout", "3600"])
        .arg("--model-path")
        .arg(&model)
        .arg(inst.task.file_text())
        .output()
        .unwrap();
    let r = json(&o);
    let status = r["status"].as_str().expect("status");
    let classes = [
        "syntax_error",
        "semantic_error",
        "plan_invalid",
        "success",
        "context_overflow",
        "domain_drift",
    ];
    assert!(classes.contains(&status), "{r}");
    assert!(r["tokens"]["prompt"].as_u64().unwrap() > 50, "{r}");
    let completion = r["tokens"]["completion"].as_u64().unwrap();
    assert!((1..=64).contains(&completion), "{r}");
    if status == "success" {
        // Possible in principle; then the plan must be real.
        assert_eq!(code(&o), 0);
        assert!(!r["plan"].as_array().unwrap().is_empty());
    } else {
        assert_eq!(r["error_class"].as_str(), Some(status), "{r}");
        assert!(
            r["error"]["message"]
                .as_str()
                .is_some_and(|m| !m.is_empty()),
            "{r}"
        );
        assert!(r["plan"].as_array().unwrap().is_empty(), "{r}");
        if status != "plan_invalid" {
            assert_eq!(code(&o), EXIT_TRANSLATION_FAILED, "{}", stderr(&o));
        }
    }
}

/// `plahx bench translate` of PLAHX with the oracle on `bench`, writing to `out`.
fn oracle_bench(dir: &Path, bench: &Path, out: &Path) -> Command {
    let mut c = plahx_in(dir);
    c.args([
        "bench",
        "translate",
        "--methods",
        "plahx",
        "--llm",
        "oracle",
    ])
    .arg("--bench")
    .arg(bench)
    .arg("--out")
    .arg(out);
    c
}

#[test]
fn bench_translate_with_the_oracle_writes_its_tables_and_figures() {
    let tmp = tempfile::tempdir().unwrap();
    let bench = generated_blocks(tmp.path(), 3);
    let out = tmp.path().join("tr");
    let o = oracle_bench(tmp.path(), &bench, &out)
        .args(["--count", "3", "--fewer-facts-runs", "off,on"])
        .output()
        .unwrap();
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let table = std::fs::read_to_string(out.join("table1_success.md")).unwrap();
    assert!(
        table.contains("100"),
        "the oracle's Z always plans: {table}"
    );
    // Every variant that ran has its column, the fewer-facts runs included.
    assert!(table.contains("| plahx-fewer |"), "{table}");
    // Fig. 2 is drawn by plotters, as an SVG and a PNG.
    let svg = std::fs::read_to_string(out.join("fig2_outcomes.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("success"), "{svg}");
    let png = std::fs::read(out.join("fig2_outcomes.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

/// Ctrl-C in the middle of a sweep keeps what is done: `results.jsonl` holds every finished
/// task (written as each was made), the tables are drawn from them, the README says the run
/// was interrupted, and the exit code is 130.
#[test]
fn an_interrupted_bench_translate_keeps_the_finished_tasks() {
    let Some(model) = embedded_model() else {
        return;
    };
    let _turn = model_turn();
    let tmp = tempfile::tempdir().unwrap();
    let bench = generated_blocks(tmp.path(), 4);
    let out = tmp.path().join("tr");
    let tasks = 8; // 4 instances, grammar on and off
    let mut child = plahx_in(tmp.path())
        .args(["bench", "translate", "--methods", "plahx", "--count", "4"])
        .args(["--grammar", "on,off", "--k-sweep", "0", "--speed", "0"])
        .args(["--shots", "1", "--max-tokens", "64", "--context", "2048"])
        .args(["--llm-timeout", "3600", "--model-path"])
        .arg(&model)
        .arg("--bench")
        .arg(&bench)
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let journal = out.join("results.jsonl");
    let first_line = || std::fs::read_to_string(&journal).is_ok_and(|t| t.contains('\n'));
    // Only a guard against a hang: the first task takes seconds.
    let patience = std::time::Instant::now() + std::time::Duration::from_secs(900);
    while !first_line() {
        assert!(
            std::time::Instant::now() < patience,
            "no record was written"
        );
        assert!(child.try_wait().unwrap().is_none(), "the sweep ended early");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    // SAFETY: the child is alive (checked above) and is our own process.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let o = child.wait_with_output().unwrap();
    assert_eq!(code(&o), 130, "{}", stderr(&o));
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&journal)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("each record is one whole JSON line"))
        .collect();
    assert!(
        !lines.is_empty() && lines.len() < tasks,
        "{} records",
        lines.len()
    );
    assert!(lines
        .iter()
        .all(|r| r["method"].as_str().unwrap().starts_with("plahx")));
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(readme.contains("Interrupted"), "{readme}");
    let with_grammar = lines.iter().filter(|r| r["method"] == "plahx").count();
    let table = std::fs::read_to_string(out.join("table1_success.md")).unwrap();
    assert!(
        table.contains(&format!("| blocks | {with_grammar} |")),
        "the table counts the finished tasks: {table}"
    );
}

/// `bench translate --resume` keeps the records of a stopped run as they are and runs only
/// the missing tasks; a last line cut short by a kill is dropped, and a broken line before
/// it is an error that names the file and line.
#[test]
fn bench_translate_resume_runs_only_the_missing_tasks() {
    let tmp = tempfile::tempdir().unwrap();
    let bench = generated_blocks(tmp.path(), 3);
    let out = tmp.path().join("tr");
    let sweep = |count: &str, resume: bool| {
        let mut c = oracle_bench(tmp.path(), &bench, &out);
        c.args(["--grammar", "on", "--no-cache", "--count", count]);
        if resume {
            c.arg("--resume");
        }
        c.output().unwrap()
    };
    let journal = out.join("results.jsonl");
    let o = sweep("2", false);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let before = std::fs::read_to_string(&journal).unwrap();
    assert_eq!(before.lines().count(), 2, "{before}");

    // A kill while the third record was being written.
    std::fs::write(&journal, format!("{before}{{\"domain\":\"blo")).unwrap();
    let o = sweep("3", true);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("dropping the unfinished last record"),
        "{}",
        stderr(&o)
    );
    let after = std::fs::read_to_string(&journal).unwrap();
    // The finished records are kept byte for byte (their measured seconds included), so they
    // were not run again.
    assert!(after.starts_with(&before), "{after}");
    let ids: std::collections::HashSet<String> = after
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["id"].to_string())
        .collect();
    assert_eq!((after.lines().count(), ids.len()), (3, 3), "{after}");
    let table = std::fs::read_to_string(out.join("table1_success.md")).unwrap();
    assert!(
        table.contains("| blocks | 3 |"),
        "all three tasks are counted: {table}"
    );

    std::fs::write(&journal, format!("not json\n{after}")).unwrap();
    let o = sweep("3", true);
    assert_ne!(code(&o), 0);
    assert!(stderr(&o).contains("results.jsonl:1:"), "{}", stderr(&o));
}
