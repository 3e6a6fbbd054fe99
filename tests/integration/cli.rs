//! The `plahx` command line as a user runs it: `plan` (JSON report, plan files, every exit
//! code), `validate` (verdicts, input errors with positions, exit codes 0/1/2), `--help`, and
//! logging through `RUST_LOG`. Everything here uses tasks written by the tests or bundled in
//! the repository, so it runs without `../shared`.

use crate::common::{self, code, json, plan_args, run, stderr, write};
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::Path;

/// A valid plan for the bundled blocksworld instance 497, worked out by hand from its `:init`
/// (b on a on e; c, d on the table) and `:goal` (b on e on d on a).
const HAND_PLAN: &[&str] = &[
    "(unstack b a)",
    "(put-down b)",
    "(unstack a e)",
    "(put-down a)",
    "(pick-up d)",
    "(stack d a)",
    "(pick-up e)",
    "(stack e d)",
    "(pick-up b)",
    "(stack b e)",
];

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn plan_lines(text: &str) -> Vec<String> {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with(';'))
        .map(String::from)
        .collect()
}

/// Runs `plahx validate` on a plan file and returns (exit code, JSON).
fn validate(domain: &Path, problem: &Path, plan: &Path) -> (i32, Value) {
    let out = run(&[
        "validate",
        "--domain",
        s(domain),
        "--problem",
        s(problem),
        "--plan",
        s(plan),
        "--json",
    ]);
    (code(&out), json(&out))
}

#[test]
fn plan_json_has_the_documented_keys_and_types() {
    for planner in ["default", "astar", "gbfs"] {
        plan_json_keys(planner);
    }
}

fn plan_json_keys(planner: &str) {
    let (d, p) = common::example_blocksworld();
    let mut args = vec!["plan", "-d", s(&d), "-p", s(&p), "--json"];
    if planner != "default" {
        args.extend(["--planner", planner]);
    }
    let out = run(&args);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        text.trim().lines().count(),
        1,
        "one JSON line only:\n{text}"
    );
    let v = json(&out);
    assert_eq!(v["status"], "solved");
    let plan = v["plan"].as_array().expect("plan is a list");
    assert!(!plan.is_empty());
    for a in plan {
        let a = a.as_str().expect("actions are strings");
        assert!(a.starts_with('(') && a.ends_with(')'), "{a}");
    }
    assert_eq!(v["length"].as_u64(), Some(plan.len() as u64));
    for key in [
        "expanded",
        "generated",
        "evaluated",
        "ground_actions",
        "ground_facts",
    ] {
        assert!(v[key].is_u64(), "`{key}` is a count: {}", v[key]);
    }
    for key in ["search_seconds", "total_seconds"] {
        assert!(
            v[key].as_f64().is_some_and(|x| x >= 0.0),
            "`{key}`: {}",
            v[key]
        );
    }
    assert!(v["search_seconds"].as_f64() <= v["total_seconds"].as_f64());
    assert!(v["ground_actions"].as_u64().unwrap() > 0);
    assert!(v["ground_facts"].as_u64().unwrap() > 0);
    if planner == "astar" {
        // A* expands at least the states along the plan before the goal.
        assert!(v["expanded"].as_u64().unwrap() >= plan.len() as u64);
        assert!(v["generated"].as_u64().unwrap() >= v["expanded"].as_u64().unwrap());
    }
}

#[test]
fn example_blocksworld_prints_a_valid_ipc_plan() {
    let out = run(&["plan", "--example", "blocksworld"]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let actions = plan_lines(&text);
    assert!(!actions.is_empty());
    assert_eq!(
        text.lines().last(),
        Some(format!("; cost = {} (unit cost)", actions.len()).as_str())
    );
    assert!(stderr(&out).contains("solved"), "{}", stderr(&out));
    let dir = tempfile::tempdir().unwrap();
    let plan = write(dir.path(), "example.plan", &text);
    let (d, p) = common::example_blocksworld();
    let (c, v) = validate(&d, &p, &plan);
    assert_eq!((c, &v["valid"]), (0, &Value::Bool(true)), "{v}");
    // The hand-made plan for the same task has 10 steps; A* + hFF finds one no longer than
    // twice that (hFF is not admissible, so optimality is not asserted here).
    assert!(actions.len() <= 2 * HAND_PLAN.len());

    let list = run(&["plan", "--example", "list"]);
    assert_eq!(code(&list), 0);
    assert!(stderr(&list).contains("blocksworld"));
    let unknown = run(&["plan", "--example", "no-such-example"]);
    assert_eq!(code(&unknown), 2);
    assert!(stderr(&unknown).contains("unknown example"));
}

#[test]
fn every_planner_and_heuristic_prints_a_plan_that_validates() {
    let dir = tempfile::tempdir().unwrap();
    let (bd, bp) = common::example_blocksworld();
    let gd = write(dir.path(), "gripper.pddl", common::GRIPPER_DOMAIN);
    let gp = write(dir.path(), "gripper-3.pddl", &common::gripper_problem(3));
    for (name, d, p) in [("blocks", &bd, &bp), ("gripper", &gd, &gp)] {
        // A* with hmax (admissible) gives the optimal length: no other plan is shorter.
        let opt = run(&plan_args(
            d,
            p,
            &["--planner", "astar", "--heuristic", "max", "--json"],
        ));
        assert_eq!(code(&opt), 0, "{}", stderr(&opt));
        let optimal = json(&opt)["length"].as_u64().unwrap() as usize;
        for planner in ["plahx", "astar", "gbfs"] {
            for h in ["ff", "add", "goalcount"] {
                if planner == "plahx" && h != "ff" {
                    continue; // plahx always uses hFF
                }
                let out = run(&plan_args(d, p, &["--planner", planner, "--heuristic", h]));
                assert_eq!(code(&out), 0, "{name} {planner} {h}: {}", stderr(&out));
                let text = String::from_utf8_lossy(&out.stdout).into_owned();
                let plan = write(dir.path(), &format!("{name}-{planner}-{h}.plan"), &text);
                let (c, v) = validate(d, p, &plan);
                assert_eq!(c, 0, "{name} {planner} {h}: {v}\n{text}");
                let len = plan_lines(&text).len();
                assert_eq!(v["length"].as_u64(), Some(len as u64));
                assert!(
                    len >= optimal,
                    "{name} {planner} {h}: {len} < optimal {optimal}"
                );
            }
        }
    }
}

#[test]
fn out_writes_an_ipc_plan_file() {
    let dir = tempfile::tempdir().unwrap();
    let (d, p) = common::example_blocksworld();
    let file = dir.path().join("found.plan");
    let out = run(&["plan", "-d", s(&d), "-p", s(&p), "--out", s(&file)]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    assert!(
        plan_lines(&String::from_utf8_lossy(&out.stdout)).is_empty(),
        "with --out the plan goes to the file only"
    );
    let text = std::fs::read_to_string(&file).expect("--out wrote the file");
    let actions = plan_lines(&text);
    assert!(text.ends_with(&format!("; cost = {} (unit cost)\n", actions.len())));
    assert!(actions
        .iter()
        .all(|a| a.starts_with('(') && a.ends_with(')')));
    assert_eq!(validate(&d, &p, &file).0, 0);
    // --json and --out together: the report on stdout, the same plan in the file.
    let file2 = dir.path().join("found2.plan");
    let out = run(&plan_args(&d, &p, &["--json", "--out", s(&file2)]));
    let v = json(&out);
    let listed: Vec<String> = v["plan"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        plan_lines(&std::fs::read_to_string(&file2).unwrap()),
        listed
    );
}

const TOGGLE_DOMAIN: &str = "\
(define (domain toggle)
  (:requirements :strips)
  (:predicates (p) (q) (r) (never))
  (:action make-q :parameters () :precondition (p) :effect (and (q) (not (p))))
  (:action make-r :parameters () :precondition (p) :effect (and (r) (not (p)))))
";

#[test]
fn unsolvable_tasks_exit_10() {
    let dir = tempfile::tempdir().unwrap();
    let d = write(dir.path(), "toggle.pddl", TOGGLE_DOMAIN);
    // No action adds `never`: unreachable even ignoring deletes.
    let p1 = write(
        dir.path(),
        "never.pddl",
        "(define (problem never) (:domain toggle) (:init (p)) (:goal (never)))",
    );
    // `q` and `r` are each reachable, but each consumes `p`: only search can prove it.
    let p2 = write(
        dir.path(),
        "both.pddl",
        "(define (problem both) (:domain toggle) (:init (p)) (:goal (and (q) (r))))",
    );
    for p in [&p1, &p2] {
        let out = run(&["plan", "-d", s(&d), "-p", s(p), "--json"]);
        assert_eq!(code(&out), 10, "{}", stderr(&out));
        let v = json(&out);
        assert_eq!(v["status"], "unsolvable");
        assert!(v["plan"].as_array().unwrap().is_empty());
        assert!(v["reason"].as_str().is_some_and(|r| !r.is_empty()), "{v}");
        let out = run(&["plan", "-d", s(&d), "-p", s(p)]);
        assert_eq!(code(&out), 10);
        assert!(stderr(&out).contains("unsolvable"), "{}", stderr(&out));
        assert!(plan_lines(&String::from_utf8_lossy(&out.stdout)).is_empty());
    }
}

#[test]
fn resource_limits_have_their_own_exit_codes() {
    // Limits are checked on A*, whose expansions and memory grow predictably.
    let dir = tempfile::tempdir().unwrap();
    let (d, p) = common::example_blocksworld();
    // The example needs more than one expansion (its plan has more than one step).
    let out = run(&plan_args(
        &d,
        &p,
        &["--planner", "astar", "--node-limit", "1", "--json"],
    ));
    assert_eq!(code(&out), 21, "{}", stderr(&out));
    let v = json(&out);
    assert_eq!(
        (v["status"].as_str(), v["limit"].as_str()),
        (Some("limit"), Some("nodes"))
    );
    assert!(v["plan"].as_array().unwrap().is_empty());
    assert!(v["expanded"].as_u64().unwrap() <= 1);

    let gd = write(dir.path(), "gripper.pddl", common::GRIPPER_DOMAIN);
    let gp = write(dir.path(), "gripper-12.pddl", &common::gripper_problem(12));
    let out = run(&plan_args(
        &gd,
        &gp,
        &["--planner", "astar", "--time-limit", "0.2", "--json"],
    ));
    assert_eq!(code(&out), 23, "{}", stderr(&out));
    let v = json(&out);
    assert_eq!(
        (v["status"].as_str(), v["limit"].as_str()),
        (Some("limit"), Some("time"))
    );
    let out = run(&plan_args(
        &gd,
        &gp,
        &["--planner", "astar", "--memory-limit", "1", "--json"],
    ));
    assert_eq!(code(&out), 22, "{}", stderr(&out));
    let v = json(&out);
    assert_eq!(v["limit"].as_str(), Some("memory"));
    // Without --json the reason is on stderr.
    let out = run(&plan_args(
        &d,
        &p,
        &["--planner", "astar", "--node-limit", "1"],
    ));
    assert_eq!(code(&out), 21);
    assert!(stderr(&out).contains("limit"), "{}", stderr(&out));
}

#[test]
fn input_errors_exit_2_and_point_at_the_source() {
    let dir = tempfile::tempdir().unwrap();
    let (d, p) = common::example_blocksworld();
    let missing = dir.path().join("missing.pddl");
    let out = run(&["plan", "-d", s(&missing), "-p", s(&p)]);
    assert_eq!(code(&out), 2);
    assert!(stderr(&out).contains("cannot read"), "{}", stderr(&out));

    let domain = std::fs::read_to_string(&d).unwrap();
    // Line 12 of the bundled domain is `  :effect (and (holding ?ob) (not (clear ?ob)) …`.
    let line12 = domain.lines().nth(11).unwrap();
    assert!(
        line12.starts_with("  :effect (and (holding ?ob)"),
        "{line12}"
    );
    let bad = domain.replacen("(and (holding ?ob)", "(and (holdin ?ob)", 1);
    let bad = write(dir.path(), "bad-domain.pddl", &bad);
    let out = run(&["plan", "-d", s(&bad), "-p", s(&p), "--json"]);
    assert_eq!(code(&out), 2);
    let err = stderr(&out);
    let pos = format!("{}:12:{}", s(&bad), "  :effect (and (".len() + 1);
    assert!(err.contains(&pos), "expected {pos} in:\n{err}");
    assert!(err.contains("unknown predicate `holdin`"), "{err}");
    assert!(
        err.contains("(and (holdin ?ob)"),
        "the snippet is shown:\n{err}"
    );
    assert!(err.contains("^^^^^^"), "{err}");

    let other = std::fs::read_to_string(&p)
        .unwrap()
        .replace("(:domain blocksworld-4ops)", "(:domain logistics)");
    let other = write(dir.path(), "other.pddl", &other);
    let out = run(&["plan", "-d", s(&d), "-p", s(&other)]);
    assert_eq!(code(&out), 2);
    assert!(stderr(&out).contains("`logistics`"), "{}", stderr(&out));
    assert!(
        stderr(&out).contains(&format!("{}:4:10", s(&other))),
        "{}",
        stderr(&out)
    );

    let binary = dir.path().join("binary.pddl");
    std::fs::write(&binary, [0x7f, b'E', b'L', b'F', 0xff, 0x00]).unwrap();
    let out = run(&["plan", "-d", s(&binary), "-p", s(&p)]);
    assert_eq!(code(&out), 2);
    assert!(stderr(&out).contains("not UTF-8"), "{}", stderr(&out));

    for args in [
        &["plan", "-d", s(&d), "-p", s(&p), "--planner", "dfs"][..],
        &["plan", "-d", s(&d), "-p", s(&p), "--heuristic", "nonsense"],
        &["plan", "-d", s(&d)],
        &["plan", "-d", s(&d), "-p", s(&p), "--time-limit", "soon"],
        &["no-such-command"],
    ] {
        let out = run(args);
        assert_eq!(code(&out), 2, "{args:?}: {}", stderr(&out));
    }
}

#[test]
fn validate_reports_verdicts_and_input_errors_with_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    let (d, p) = common::example_blocksworld();
    let plan = |name: &str, lines: &[&str]| write(dir.path(), name, &(lines.join("\n") + "\n"));

    let ok = plan("ok.plan", HAND_PLAN);
    let (c, v) = validate(&d, &p, &ok);
    assert_eq!(c, 0, "{v}");
    assert_eq!(v["valid"], true);
    assert_eq!(v["verdict"], "valid");
    assert_eq!(v["length"], 10);
    // Comments, blank lines, step prefixes and upper case are accepted.
    let mut decorated = vec!["; a comment", ""];
    decorated.push("0: (UNSTACK B A)");
    decorated.extend(&HAND_PLAN[1..]);
    assert_eq!(validate(&d, &p, &plan("decorated.plan", &decorated)).0, 0);

    // Step 2 dropped: (unstack a e) needs the hand empty, but b is still held.
    let mut dropped = HAND_PLAN.to_vec();
    dropped.remove(1);
    let (c, v) = validate(&d, &p, &plan("dropped.plan", &dropped));
    assert_eq!(c, 1, "{v}");
    assert_eq!(v["valid"], false);
    assert_eq!(v["verdict"], "inapplicable_step");
    assert_eq!(v["step"], 2);
    assert_eq!(v["line"], 2);
    assert_eq!(v["action"], "(unstack a e)");
    assert_eq!(v["unsatisfied"], serde_json::json!(["(handempty)"]));

    // Last step cut: every step applies, `(on b e)` is missing at the end.
    let (c, v) = validate(&d, &p, &plan("cut.plan", &HAND_PLAN[..9]));
    assert_eq!(c, 1, "{v}");
    assert_eq!(v["verdict"], "goal_not_reached");
    assert_eq!(v["unmet"], serde_json::json!(["(on b e)"]));
    // Without --json: a sentence on stdout, same exit code.
    let out = run(&[
        "validate",
        "-d",
        s(&d),
        "-p",
        s(&p),
        "--plan",
        s(&dir.path().join("cut.plan")),
    ]);
    assert_eq!(code(&out), 1);
    assert!(String::from_utf8_lossy(&out.stdout).contains("(on b e)"));

    // Input errors, each with the plan file's line and column.
    let cases: &[(&str, &str, &str, usize, usize)] = &[
        (
            "unknown-action.plan",
            "(fly b a)",
            "unknown action `fly`",
            3,
            2,
        ),
        (
            "unknown-object.plan",
            "(pick-up z)",
            "unknown object `z`",
            3,
            10,
        ),
        (
            "arity.plan",
            "(stack a)",
            "wrong number of arguments: `stack` takes 2, found 1",
            3,
            1,
        ),
        ("malformed.plan", "pick-up a", "malformed plan line", 3, 1),
        ("unclosed.plan", "(pick-up a", "malformed plan line", 3, 1),
    ];
    for (name, line, message, l, col) in cases {
        let mut lines = HAND_PLAN[..2].to_vec();
        lines.push(line);
        let f = plan(name, &lines);
        let (c, v) = validate(&d, &p, &f);
        assert_eq!(c, 2, "{name}: {v}");
        assert_eq!(v["verdict"], "input_error");
        assert!(v["valid"].is_null());
        assert!(
            v["error"].as_str().unwrap().contains(message),
            "{name}: {v}"
        );
        assert_eq!(v["position"], format!("{}:{l}:{col}", s(&f)), "{name}");
        let out = run(&["validate", "-d", s(&d), "-p", s(&p), "--plan", s(&f)]);
        assert_eq!(code(&out), 2);
        assert!(stderr(&out).contains(&format!("{}:{l}:{col}", s(&f))));
    }
    // Missing plan file, and a broken domain: input errors too.
    let out = run(&[
        "validate",
        "-d",
        s(&d),
        "-p",
        s(&p),
        "--plan",
        s(&dir.path().join("none.plan")),
    ]);
    assert_eq!(code(&out), 2);
    let broken = write(dir.path(), "broken.pddl", "(define (domain x)");
    let out = run(&["validate", "-d", s(&broken), "-p", s(&p), "--plan", s(&ok)]);
    assert_eq!(code(&out), 2);
    assert!(stderr(&out).contains(&format!("{}:1:1", s(&broken))));
}

/// The `code  description` lines of an exit-code table in help text.
fn documented_codes(help: &str) -> BTreeSet<i32> {
    help.lines()
        .skip_while(|l| !l.starts_with("Exit codes"))
        .filter_map(|l| {
            let mut words = l.split_whitespace();
            let n = words.next()?.parse().ok()?;
            words.next().map(|_| n)
        })
        .collect()
}

#[test]
fn help_lists_the_exit_codes_the_commands_use() {
    // The codes the tests above observe.
    let observed: BTreeSet<i32> = [0, 1, 2, 10, 21, 22, 23].into();
    for args in [&["--help"][..], &["plan", "--help"]] {
        let out = run(args);
        assert_eq!(code(&out), 0);
        let help = String::from_utf8_lossy(&out.stdout);
        let documented = documented_codes(&help);
        assert!(
            observed.is_subset(&documented),
            "{args:?}: documented {documented:?}, used {observed:?}\n{help}"
        );
        assert!(help.contains("unsolvable") && help.contains("input error"));
    }
    let out = run(&["validate", "--help"]);
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(
        help.contains("0 valid") && help.contains("1 invalid") && help.contains("2 input error"),
        "{help}"
    );
    let out = run(&["plan", "--help"]);
    let help = String::from_utf8_lossy(&out.stdout);
    for flag in [
        "--domain",
        "--problem",
        "--planner",
        "--heuristic",
        "--time-limit",
        "--out",
        "--json",
    ] {
        assert!(help.contains(flag), "plan --help lacks {flag}");
    }
}

#[test]
fn logs_go_to_stderr_and_follow_rust_log() {
    let (d, p) = common::example_blocksworld();
    let quiet = common::plahx()
        .args(["plan", "-d", s(&d), "-p", s(&p), "--json"])
        .env_remove("RUST_LOG")
        .output()
        .unwrap();
    assert_eq!(code(&quiet), 0);
    assert!(!stderr(&quiet).contains("INFO"), "{}", stderr(&quiet));
    let verbose = common::plahx()
        .args(["plan", "-d", s(&d), "-p", s(&p), "--json"])
        .env("RUST_LOG", "info")
        .output()
        .unwrap();
    assert_eq!(code(&verbose), 0);
    let err = stderr(&verbose);
    assert!(err.contains("INFO") && err.contains("grounded"), "{err}");
    assert!(
        !err.contains('\u{1b}'),
        "no colour codes when stderr is not a terminal"
    );
    // The logs never reach stdout: it still holds exactly the JSON report.
    assert_eq!(json(&verbose)["status"], "solved");
}

#[test]
fn bench_compare_explains_missing_benchmarks_and_planner() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(&["bench", "compare", "--shared", s(dir.path())]);
    assert_eq!(code(&out), 2);
    let err = stderr(&out);
    assert!(
        err.contains("benchmarks/") && err.contains(s(dir.path())),
        "{err}"
    );
    std::fs::create_dir(dir.path().join("benchmarks")).unwrap();
    let missing = dir.path().join("no-such-fast-downward.py");
    let out = run(&[
        "bench",
        "compare",
        "--shared",
        s(dir.path()),
        "--fast-downward",
        s(&missing),
    ]);
    assert_eq!(code(&out), 2);
    assert!(stderr(&out).contains(s(&missing)), "{}", stderr(&out));
    let out = run(&["bench", "compare", "--help"]);
    let help = String::from_utf8_lossy(&out.stdout);
    for flag in [
        "--shared",
        "--fast-downward",
        "--instances",
        "--repeat",
        "--timeout",
        "--json",
    ] {
        assert!(help.contains(flag), "bench compare --help lacks {flag}");
    }
}

#[test]
fn a_reader_that_stops_early_ends_plahx_quietly() {
    // `plahx plan --json | head -c 0`: the read end is closed before plahx writes.
    let mut child = common::plahx()
        .args(["plan", "--example", "blocksworld", "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("plahx starts");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("plahx ends");
    assert!(!stderr(&out).contains("panicked"), "{}", stderr(&out));
    assert_eq!(code(&out), 141, "SIGPIPE's status: {}", stderr(&out));
}
