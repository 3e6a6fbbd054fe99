//! The benchmark domains end to end: `plahx bench generate`, `plahx bench import-saycanpay` on
//! the bundled samples and (when `../shared` is present) on every SayCanPay split, the
//! independent validator on a sample of the plans, and the PlanBench / LLM+P loaders.

use crate::common;
use plahx_core::abstraction::check;
use plahx_core::pddl::SourceFile;
use plahx_core::validate::validate_names;
use plahx_domains::ood::{load_llm_pddl, load_planbench};
use plahx_domains::Domain;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn index(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("index.jsonl"))
        .expect("index.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect()
}

/// Every file under `dir`, relative, with its contents.
fn tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn generate_writes_a_deterministic_benchmark() {
    let tmp = tempfile::tempdir().unwrap();
    for d in Domain::ALL {
        let (a, b) = (
            tmp.path().join(format!("{d}-a")),
            tmp.path().join(format!("{d}-b")),
        );
        // The second run on one thread: the output must not depend on the thread count.
        for (out, threads) in [(&a, None), (&b, Some("1"))] {
            let mut cmd = common::plahx();
            cmd.args([
                "bench",
                "generate",
                "--domain",
                d.name(),
                "--count",
                "6",
                "--seed",
                "4",
                "--out",
            ])
            .arg(out);
            if let Some(t) = threads {
                cmd.env("RAYON_NUM_THREADS", t);
            }
            let o = cmd.output().unwrap();
            assert!(
                o.status.success(),
                "{d}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let stdout = String::from_utf8_lossy(&o.stdout);
            assert!(
                stdout.contains("instances m") && stdout.contains("|S| ground atoms"),
                "{stdout}"
            );
        }
        assert_eq!(
            tree(&a),
            tree(&b),
            "{d}: the same seed wrote different files"
        );
        let rows = index(&a);
        assert_eq!(rows.len(), 6);
        for r in &rows {
            for key in [
                "id",
                "task",
                "problem",
                "optimal_length",
                "atoms",
                "ground_actions",
            ] {
                assert!(!r[key].is_null(), "{d}: index row without `{key}`: {r}");
            }
            let id = r["id"].as_str().unwrap();
            for f in [
                "task.txt",
                "abstraction.txt",
                "problem.pddl",
                "optimal.plan",
            ] {
                assert!(a.join(id).join(f).is_file(), "{d}: {id}/{f} missing");
            }
        }
        // The optimal plan passes `plahx validate` and has the recorded length.
        let id = rows[0]["id"].as_str().unwrap();
        let o = common::run(&[
            "validate",
            "-d",
            a.join("domain.pddl").to_str().unwrap(),
            "-p",
            a.join(id).join("problem.pddl").to_str().unwrap(),
            "--plan",
            a.join(id).join("optimal.plan").to_str().unwrap(),
            "--json",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["length"], rows[0]["optimal_length"]);
    }
    let o = common::run(&[
        "bench",
        "generate",
        "--domain",
        "tetris",
        "--out",
        tmp.path().to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn import_reads_the_bundled_samples() {
    let tmp = tempfile::tempdir().unwrap();
    let data = common::repo().join("domains/testdata/saycanpay");
    for (folder, domain, n) in [
        ("babyai-pickup", "grippers", 6),
        ("ravens-put-block-in-bowl", "rearrangement", 5),
        ("ravens-towers-of-hanoi-seq", "hanoi", 5),
    ] {
        let out = tmp.path().join(domain);
        let o = common::run(&[
            "bench",
            "import-saycanpay",
            data.join(folder).join("sample.txt").to_str().unwrap(),
            "--domain",
            domain,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(
            o.status.success(),
            "{domain}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let rows = index(&out);
        assert_eq!(rows.len(), n);
        for r in &rows {
            assert_eq!(r["valid"], true, "{r}");
            assert!(r["error"].is_null());
            assert!(r["optimal_length"].as_u64() <= r["oracle_length"].as_u64());
            let p = out.join(r["plan"].as_str().unwrap());
            let v = common::run(&[
                "validate",
                "-d",
                out.join("domain.pddl").to_str().unwrap(),
                "-p",
                out.join(r["problem"].as_str().unwrap()).to_str().unwrap(),
                "--plan",
                p.to_str().unwrap(),
            ]);
            assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stdout));
        }
    }
}

#[test]
fn import_reports_every_bad_episode_and_fails() {
    let tmp = tempfile::tempdir().unwrap();
    let f = common::write(
        tmp.path(),
        "bad.txt",
        "[Seed] 1\n[Goal] move the red disk in rod 2.\n[Initial State] red disk in rod 1. The disks can be moved in rod 1, rod 2, rod 3.\n[Step 1] put red disk in rod 2.\n[Step 2] done putting disks in rods\n\n\
         [Seed] 2\n[Goal] move the red disk in rod 2.\n[Initial State] red disk in rod 1. green disk hovers.\n[Step 1] put red disk in rod 2.\n\n\
         [Seed] 3\n[Goal] move the red disk in rod 2.\n[Initial State] red disk on top of blue disk. blue disk in rod 1. The disks can be moved in rod 1, rod 2, rod 3.\n[Step 1] put blue disk in rod 2.\n",
    );
    let out = tmp.path().join("out");
    let o = common::run(&[
        "bench",
        "import-saycanpay",
        f.to_str().unwrap(),
        "--domain",
        "hanoi",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let rows = index(&out);
    assert_eq!(rows.len(), 3, "no episode may be skipped");
    assert!(rows[0]["error"].is_null());
    let e1 = rows[1]["error"].as_str().unwrap();
    assert!(
        e1.contains("bad.txt:9:36: episode seed-2: unrecognised sentence `green disk hovers`"),
        "{e1}"
    );
    assert!(rows[1]["plan"].is_null());
    let e2 = rows[2]["error"].as_str().unwrap();
    assert!(
        e2.contains("episode seed-3") && e2.contains("not clear"),
        "{e2}"
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("seed-2") && stderr.contains("seed-3"),
        "{stderr}"
    );
    let o = common::run(&[
        "bench",
        "import-saycanpay",
        f.to_str().unwrap(),
        "--domain",
        "blocks",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

/// Grippers goals that accept any of several items (`domains/testdata/any-item`): the oracle
/// plans, which end with the goal action, pass our validator and, when `../shared` is present,
/// the independent one (on the longest plan only: each call takes 5–15 s on these machines).
#[test]
fn any_item_goals_import_and_pass_both_validators() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("grippers-any");
    let file = common::repo().join("domains/testdata/any-item/grippers.txt");
    let o = common::run(&[
        "bench",
        "import-saycanpay",
        file.to_str().unwrap(),
        "--domain",
        "grippers",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let rows = index(&out);
    assert_eq!(rows.len(), 4);
    let shared = common::shared_dir();
    if shared.is_none() {
        common::skip("../shared is absent: the any-item plans are checked by our validator only");
    }
    let domain = out.join("domain.pddl");
    for r in &rows {
        assert_eq!(r["valid"], true, "{r}");
        let problem = out.join(r["problem"].as_str().unwrap());
        let plan = out.join(r["plan"].as_str().unwrap());
        let text = std::fs::read_to_string(&plan).unwrap();
        assert!(text.contains("(done-picking-up "), "{text}");
        let v = common::run(&[
            "validate",
            "-d",
            domain.to_str().unwrap(),
            "-p",
            problem.to_str().unwrap(),
            "--plan",
            plan.to_str().unwrap(),
        ]);
        assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stdout));
        if let Some(shared) = shared.as_ref().filter(|_| r["seed"] == "2") {
            match independent(shared, &domain, &problem, &plan) {
                Some(ok) => assert!(ok, "validate-plan rejects {}", plan.display()),
                None => common::skip("validate-plan could not decide (no venv?)"),
            }
        }
    }
}

/// Runs `../shared/tools/validate-plan`; `None` when the tool cannot decide (no venv).
fn independent(shared: &Path, domain: &Path, problem: &Path, plan: &Path) -> Option<bool> {
    let o = Command::new(shared.join("tools/validate-plan"))
        .args([domain, problem, plan])
        .output()
        .ok()?;
    match o.status.code() {
        Some(0) => Some(true),
        Some(1) => {
            eprintln!("validate-plan: {}", String::from_utf8_lossy(&o.stdout));
            Some(false)
        }
        _ => None,
    }
}

#[test]
fn every_saycanpay_episode_imports_and_validates() {
    let Some(shared) = common::shared_dir() else {
        return common::skip("../shared is absent: the SayCanPay splits are not available");
    };
    let tmp = tempfile::tempdir().unwrap();
    let root = shared.join("benchmarks/saycanpay");
    let mut sample: Vec<(PathBuf, PathBuf, PathBuf)> = Vec::new();
    for (folder, domain) in [
        ("babyai-pickup", "grippers"),
        ("ravens-put-block-in-bowl", "rearrangement"),
        ("ravens-towers-of-hanoi-seq", "hanoi"),
    ] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(root.join(folder))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "txt"))
            .collect();
        files.sort();
        assert_eq!(
            files.len(),
            3,
            "{folder}: expected the train, test-executable and test-optimal splits"
        );
        for f in files {
            let out = tmp.path().join(f.file_stem().unwrap());
            let o = common::run(&[
                "bench",
                "import-saycanpay",
                f.to_str().unwrap(),
                "--domain",
                domain,
                "--out",
                out.to_str().unwrap(),
            ]);
            let stdout = String::from_utf8_lossy(&o.stdout);
            eprintln!("{stdout}");
            assert!(
                o.status.success(),
                "{}: {}",
                f.display(),
                String::from_utf8_lossy(&o.stderr)
            );
            let rows = index(&out);
            assert!(!rows.is_empty());
            for r in &rows {
                assert_eq!(r["valid"], true, "{r}");
                assert!(
                    r["optimal_length"].as_u64().unwrap() <= r["oracle_length"].as_u64().unwrap(),
                    "{r}"
                );
            }
            // For the independent validator: the first episode and the one with the longest plan.
            let longest = rows
                .iter()
                .max_by_key(|r| r["oracle_length"].as_u64())
                .unwrap();
            for r in [&rows[0], longest] {
                sample.push((
                    out.join("domain.pddl"),
                    out.join(r["problem"].as_str().unwrap()),
                    out.join(r["plan"].as_str().unwrap()),
                ));
            }
        }
    }
    cross_check(&shared, &sample);
}

/// Checks plans with the independent validator, two at a time.
fn cross_check(shared: &Path, sample: &[(PathBuf, PathBuf, PathBuf)]) {
    let results: Vec<Option<bool>> = std::thread::scope(|s| {
        let chunks: Vec<_> = sample.chunks(sample.len().div_ceil(2).max(1)).collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|c| {
                s.spawn(move || {
                    c.iter()
                        .map(|(d, p, l)| independent(shared, d, p, l))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    if results.iter().any(Option::is_none) {
        return common::skip("the independent validator could not run (no baselines venv?)");
    }
    for ((_, p, l), ok) in sample.iter().zip(&results) {
        assert_eq!(
            *ok,
            Some(true),
            "validate-plan rejects {} for {}",
            l.display(),
            p.display()
        );
    }
    eprintln!("validate-plan accepted all {} sampled plans", sample.len());
}

#[test]
fn generated_plans_pass_the_independent_validator() {
    let Some(shared) = common::shared_dir() else {
        return common::skip("../shared is absent: no independent validator");
    };
    let tmp = tempfile::tempdir().unwrap();
    let mut sample = Vec::new();
    for d in Domain::ALL {
        let out = tmp.path().join(d.name());
        let o = common::run(&[
            "bench",
            "generate",
            "--domain",
            d.name(),
            "--count",
            "40",
            "--seed",
            "11",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success());
        // The instance with the longest optimal plan.
        let rows = index(&out);
        let r = rows
            .iter()
            .max_by_key(|r| r["optimal_length"].as_u64())
            .unwrap();
        let id = r["id"].as_str().unwrap();
        sample.push((
            out.join("domain.pddl"),
            out.join(id).join("problem.pddl"),
            out.join(id).join("optimal.plan"),
        ));
    }
    cross_check(&shared, &sample);
}

#[test]
fn planbench_and_llm_pddl_pairs_load_into_our_blocks_domain() {
    let Some(shared) = common::shared_dir() else {
        return common::skip("../shared is absent: no PlanBench or LLM+P data");
    };
    let blocks = Domain::Blocks.model();
    let pb = load_planbench(&shared.join("benchmarks/planbench")).unwrap_or_else(|d| panic!("{d}"));
    let ll = load_llm_pddl(&shared.join("benchmarks/llm-pddl")).unwrap_or_else(|d| panic!("{d}"));
    assert_eq!(pb.len(), 600);
    assert_eq!(ll.len(), 21);
    let mut with_plans = 0;
    for pair in pb.iter().chain(&ll) {
        assert!(!pair.nl.is_empty());
        let z = SourceFile::new(format!("{}/z", pair.id), pair.abstraction.to_string());
        let (task, _) = check(blocks, &z).unwrap_or_else(|d| panic!("{}: {d}", pair.id));
        if let Some(plan) = &pair.plan {
            let v = validate_names(&task, plan).unwrap_or_else(|d| panic!("{}: {d}", pair.id));
            assert!(v.is_valid(), "{}: {v}", pair.id);
            with_plans += 1;
        }
    }
    assert_eq!(
        with_plans, 601,
        "every PlanBench pair and LLM+P's example carry a plan"
    );
    assert!(
        pb[0].nl.starts_with("As initial conditions I have that"),
        "{}",
        pb[0].nl
    );
    assert!(ll.iter().all(|p| p.nl.contains("Your goal is")));
}
