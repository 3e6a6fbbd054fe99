//! `plahx validate` against the independent validator in `../shared/tools` (pddl-pyvalidator,
//! or VAL where installed), on plans `plahx plan` finds and on deterministic corruptions of
//! them: a step dropped, two adjacent steps swapped, an argument changed to another object of
//! a compatible type, the last step cut, and (for the typed domains with several types) an
//! argument changed to an object of the wrong type. Both must give the same verdict on every
//! plan and, when the plan is invalid, name the same failing step (or the goal), and the
//! unsatisfied preconditions or unmet goal atoms the reference prints must be among ours.
//!
//! Instances: IPC (blocks, gripper, logistics00/98, depot, miconic, hanoi; untyped STRIPS),
//! PlanBench blocksworld, PDDLGym (typed blocks and untyped ones) and a typed domain with a
//! type hierarchy and negative preconditions written here (PDDLGym's own negative-precondition
//! domain, rearrangement, cannot be read by the reference: it names an action and a predicate
//! `pick`). Skips with a printed reason when `../shared` or its tools are absent.
//!
//! Speed: one `validate-plan` call takes 2–8 s on these machines, nearly all of it the venv
//! check and Python imports, so the cases run on two threads, each feeding its plans to one
//! Python process that calls `validate_plan.validate` (the function behind `validate-plan`'s
//! command line) once per plan. The test checks that this gives the command line's answers on
//! two plans, and falls back to one `validate-plan` call per plan if the driver fails.
//! IPC logistics00 is left out: the reference reads its `(in ?obj ?obj)` declaration (a repeated
//! parameter name) as a predicate of arity 1 and refuses the domain.

use crate::common::{self, code, json, plan_args, run};
use plahx_core::pddl::{load_task, LiftedTask, ObjectId};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// A typed domain with a hierarchy (`room`, `hall` < `place`) and negative preconditions.
const KEYS_DOMAIN: &str = "\
(define (domain keys)
  (:requirements :strips :typing :negative-preconditions)
  (:types room hall - place key)
  (:predicates (at ?p - place) (link ?a - place ?b - place) (locked ?p - place)
               (key-at ?k - key ?p - place) (opens ?k - key ?p - place) (holding ?k - key)
               (visited ?p - place))
  (:action move :parameters (?from - place ?to - place)
    :precondition (and (at ?from) (link ?from ?to) (not (locked ?to)))
    :effect (and (not (at ?from)) (at ?to) (visited ?to)))
  (:action take :parameters (?k - key ?p - place)
    :precondition (and (at ?p) (key-at ?k ?p) (not (holding ?k)))
    :effect (and (holding ?k) (not (key-at ?k ?p))))
  (:action drop :parameters (?k - key ?p - place)
    :precondition (and (at ?p) (holding ?k))
    :effect (and (key-at ?k ?p) (not (holding ?k))))
  (:action unlock :parameters (?k - key ?from - place ?to - room)
    :precondition (and (at ?from) (link ?from ?to) (locked ?to) (holding ?k) (opens ?k ?to))
    :effect (not (locked ?to))))
";

const KEYS_PROBLEMS: &[(&str, &str)] = &[
    (
        "keys-1",
        "(define (problem keys-1) (:domain keys)
  (:objects h0 - hall r1 r2 r3 r4 - room k1 k2 - key)
  (:init (at h0) (link h0 r1) (link r1 h0) (link r1 r2) (link r2 r1) (link r2 r3) (link r3 r2)
         (link r3 r4) (link r4 r3) (locked r2) (locked r4) (key-at k1 r1) (key-at k2 r1)
         (opens k1 r2) (opens k2 r4))
  (:goal (and (visited r4) (key-at k1 h0))))",
    ),
    (
        "keys-2",
        "(define (problem keys-2) (:domain keys)
  (:objects h0 h1 - hall r1 r2 r3 - room k1 k2 k3 - key)
  (:init (at r1) (link r1 h0) (link h0 r1) (link h0 r2) (link r2 h0) (link h0 h1) (link h1 h0)
         (link h1 r3) (link r3 h1) (locked r2) (locked r3) (key-at k1 h1) (key-at k2 r2)
         (key-at k3 r1) (opens k1 r2) (opens k2 r3) (opens k3 r1))
  (:goal (and (visited r3) (key-at k3 r3) (not (holding k1)))))",
    ),
];

struct Instance {
    name: String,
    domain: PathBuf,
    problem: PathBuf,
}

fn instances(shared: &Path, tmp: &Path) -> Vec<Instance> {
    let b = shared.join("benchmarks");
    let ipc = b.join("ipc").join("downward-benchmarks");
    let hanoi = b.join("ipc/classical-domains/classical/hanoi");
    let pb = b.join("planbench/plan-bench/instances/blocksworld");
    let gym = b.join("pddlgym").join("pddl");
    let mut v = Vec::new();
    let mut add = |name: &str, domain: PathBuf, problem: PathBuf| {
        v.push(Instance {
            name: name.to_string(),
            domain,
            problem,
        })
    };
    for (dir, p) in [
        ("blocks", "probBLOCKS-4-0"),
        ("blocks", "probBLOCKS-6-1"),
        ("gripper", "prob01"),
        ("logistics98", "prob31"),
        ("depot", "p01"),
        ("miconic", "s3-0"),
    ] {
        add(
            &format!("ipc/{dir}/{p}"),
            ipc.join(dir).join("domain.pddl"),
            ipc.join(dir).join(format!("{p}.pddl")),
        );
    }
    add(
        "ipc/hanoi/pfile3",
        hanoi.join("domain.pddl"),
        hanoi.join("pfile3.pddl"),
    );
    for (set, p) in [
        ("generated_basic", "instance-1"),
        ("generated_basic_3", "instance-1"),
    ] {
        add(
            &format!("planbench/{set}/{p}"),
            pb.join("generated_domain.pddl"),
            pb.join(set).join(format!("{p}.pddl")),
        );
    }
    for (d, p) in [
        ("blocks_operator_actions", "problem1"),
        ("generated_blocks", "problem0"),
        ("hanoi_operator_actions", "problem0"),
        ("gripper", "prob01"),
    ] {
        add(
            &format!("pddlgym/{d}/{p}"),
            gym.join(format!("{d}.pddl")),
            gym.join(d).join(format!("{p}.pddl")),
        );
    }
    let kd = common::write(tmp, "keys-domain.pddl", KEYS_DOMAIN);
    for (name, text) in KEYS_PROBLEMS {
        let kp = common::write(tmp, &format!("{name}.pddl"), text);
        add(&format!("local/{name}"), kd.clone(), kp);
    }
    v
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// `(name a b)` → `["name", "a", "b"]`.
fn words(action: &str) -> Vec<String> {
    action
        .trim_matches(|c| c == '(' || c == ')')
        .split_whitespace()
        .map(String::from)
        .collect()
}

fn unwords(w: &[String]) -> String {
    format!("({})", w.join(" "))
}

/// Runs `plahx plan` (A* + hFF, deterministic) and returns the printed plan.
fn find_plan(inst: &Instance) -> Vec<String> {
    let out = run(&plan_args(
        &inst.domain,
        &inst.problem,
        &["--planner", "astar", "--json", "--time-limit", "120"],
    ));
    assert_eq!(
        code(&out),
        0,
        "{}: plahx plan failed: {}",
        inst.name,
        common::stderr(&out)
    );
    json(&out)["plan"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap().to_string())
        .collect()
}

/// The deterministic corruptions of a found plan, by name.
fn variants(task: &LiftedTask, plan: &[String]) -> Vec<(&'static str, Vec<String>)> {
    let n = plan.len();
    let mut out = vec![("found", plan.to_vec())];
    if n >= 2 {
        let mut dropped = plan.to_vec();
        dropped.remove(n / 3);
        out.push(("step-dropped", dropped));
        let mut i = (n / 2).saturating_sub(1);
        while i + 2 < n && plan[i] == plan[i + 1] {
            i += 1;
        }
        let mut swapped = plan.to_vec();
        swapped.swap(i, i + 1);
        out.push(("steps-swapped", swapped));
    }
    out.push(("last-cut", plan[..n - 1].to_vec()));
    // Argument changes: from the middle step on (cyclically), the first argument for which
    // another object exists, of a compatible type or (second variant) of a wrong type.
    let steps: Vec<Vec<String>> = plan.iter().map(|a| words(a)).collect();
    let pick = |compatible: bool| -> Option<Vec<String>> {
        for k in 0..n {
            let i = (n / 2 + k) % n;
            let w = &steps[i];
            let schema = &task.domain.schemas[task.domain.schema_id(&w[0])?];
            for (j, param) in schema.params.iter().enumerate() {
                let current = task.object_id(&w[j + 1])?;
                let replacement: Option<ObjectId> = if compatible {
                    let c = task.candidates(&param.types);
                    let at = c.iter().position(|&o| o == current).unwrap_or(0);
                    (1..c.len()).map(|d| c[(at + d) % c.len()]).next()
                } else {
                    (0..task.objects.len() as ObjectId).find(|&o| !task.fits(o, &param.types))
                };
                if let Some(r) = replacement {
                    let mut changed = plan.to_vec();
                    let mut nw = w.clone();
                    nw[j + 1] = task.objects[r as usize].name.clone();
                    changed[i] = unwords(&nw);
                    return Some(changed);
                }
            }
        }
        None
    };
    if let Some(p) = pick(true) {
        out.push(("argument-changed", p));
    }
    if let Some(p) = pick(false) {
        out.push(("argument-wrong-type", p));
    }
    out
}

/// How the reference validator is invoked.
struct Reference {
    tools: PathBuf,
    python: PathBuf,
}

fn reference(shared: &Path) -> Result<Reference, String> {
    let tools = shared.join("tools");
    let install = tools.join("install-baselines");
    if !tools.join("validate-plan").is_file() || !install.is_file() {
        return Err(format!(
            "{} has no validate-plan / install-baselines",
            tools.display()
        ));
    }
    let out = Command::new(&install)
        .output()
        .map_err(|e| format!("cannot run {}: {e}", install.display()))?;
    if !out.status.success() {
        return Err(format!(
            "install-baselines failed: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let venv = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim().to_string());
    let python = venv.join("bin").join("python");
    if !python.is_file() {
        return Err(format!("no python in {}", venv.display()));
    }
    Ok(Reference { tools, python })
}

/// Runs `validate_plan.validate` — the function behind `validate-plan`'s command line — on
/// many plans in one Python process: the imports cost seconds, a plan a fraction of one.
const BATCH_DRIVER: &str = r#"
import json, sys
sys.path.insert(0, sys.argv[1])
from validate_plan import validate
for line in sys.stdin:
    d, p, plan = json.loads(line)
    try:
        r = validate(d, p, plan)
    except Exception as e:
        r = {"valid": None, "reason": f"batch driver: {type(e).__name__}: {e}"}
    print(json.dumps(r), flush=True)
"#;

/// The reference's JSON verdict and the exit code `validate-plan` gives it (0 valid,
/// 1 invalid, 2 undecided), for each of `cases`, in order. Falls back to one
/// `validate-plan` call per plan when the batch driver does not work.
fn reference_batch(r: &Reference, cases: &[(&Instance, &Path)]) -> Vec<(i32, Value)> {
    use std::io::Write;
    let input: String = cases
        .iter()
        .map(|(i, p)| serde_json::json!([s(&i.domain), s(&i.problem), s(p)]).to_string() + "\n")
        .collect();
    let child = Command::new(&r.python)
        .arg("-c")
        .arg(BATCH_DRIVER)
        .arg(&r.tools)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn();
    if let Ok(mut child) = child {
        let mut stdin = child.stdin.take().unwrap();
        let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()));
        let out = child.wait_with_output().expect("the batch driver finishes");
        let _ = writer.join();
        let lines: Vec<Value> = String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter_map(|l| serde_json::from_str(l).ok())
            .collect();
        if out.status.success() && lines.len() == cases.len() {
            return lines
                .into_iter()
                .map(|v| {
                    let c = match v["valid"].as_bool() {
                        Some(true) => 0,
                        Some(false) => 1,
                        None => 2,
                    };
                    (c, v)
                })
                .collect();
        }
        eprintln!(
            "the batch driver failed ({}), calling validate-plan once per plan",
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    cases.iter().map(|(i, p)| reference_cli(r, i, p)).collect()
}

/// One call of `../shared/tools/validate-plan`.
fn reference_cli(r: &Reference, inst: &Instance, plan: &Path) -> (i32, Value) {
    let out = Command::new(r.tools.join("validate-plan"))
        .args([s(&inst.domain), s(&inst.problem), s(plan)])
        .output()
        .expect("validate-plan runs");
    let text = String::from_utf8_lossy(&out.stdout);
    (
        out.status.code().unwrap_or(-1),
        serde_json::from_str(text.trim()).unwrap_or(Value::Null),
    )
}

/// Reads the reference's verdict: `valid`, and its `reason` such as
/// `INVALID | step 2 (unlock k1 r1 r2) inapplicable; unsatisfied: holding(k1) | unmet goals: …`
/// or `STRUCTURE_ERROR | Step 8: Action 'move' — parameter 1 expects type …`.
fn theirs(code: i32, v: &Value) -> Verdict {
    let reason = v["reason"].as_str().unwrap_or("").to_string();
    match (code, v["valid"].as_bool()) {
        (0, Some(true)) => Verdict::Valid,
        (1, Some(false)) => {
            let parts: Vec<&str> = reason.split(" | ").collect();
            let step = parts.iter().find_map(|p| {
                let l = p.trim_start().to_ascii_lowercase();
                let rest = l.strip_prefix("step ")?;
                let num: String = rest.chars().take_while(char::is_ascii_digit).collect();
                let n: usize = num.parse().ok()?;
                let unsat = p
                    .split_once("unsatisfied: ")
                    .map(|(_, u)| split_atoms(u))
                    .unwrap_or_default();
                Some((n, unsat))
            });
            let goals = parts
                .iter()
                .find_map(|p| p.trim().strip_prefix("unmet goals: "))
                .map(split_atoms);
            match (step, goals) {
                (Some((n, u)), _) => Verdict::Step(n, u),
                (None, Some(g)) => Verdict::Goal(g),
                (None, None) => Verdict::Other(format!("unreadable reason: {reason}")),
            }
        }
        (c, _) => Verdict::Other(format!("exit {c}: {v}")),
    }
}

/// One verdict, normalised for comparison.
#[derive(Debug, Clone, PartialEq)]
enum Verdict {
    Valid,
    /// Step (1-based) and the unsatisfied atoms listed, as `(pred a b)` / `(not (pred a))`.
    Step(usize, Vec<String>),
    /// The unmet goal atoms listed.
    Goal(Vec<String>),
    /// The reference could not decide, or its reason could not be read.
    Other(String),
}

fn ours(inst: &Instance, plan: &Path) -> Verdict {
    let out = run(&[
        "validate",
        "-d",
        s(&inst.domain),
        "-p",
        s(&inst.problem),
        "--plan",
        s(plan),
        "--json",
    ]);
    let v = json(&out);
    let list = |k: &str| -> Vec<String> {
        v[k].as_array()
            .map(|a| {
                a.iter()
                    .filter_map(Value::as_str)
                    .map(String::from)
                    .collect()
            })
            .unwrap_or_default()
    };
    match (code(&out), v["verdict"].as_str()) {
        (0, Some("valid")) => Verdict::Valid,
        (1, Some("inapplicable_step")) => {
            Verdict::Step(v["step"].as_u64().unwrap() as usize, list("unsatisfied"))
        }
        (1, Some("goal_not_reached")) => Verdict::Goal(list("unmet")),
        (c, _) => Verdict::Other(format!("exit {c}: {v}")),
    }
}

/// `on(b, a)` → `(on b a)`, `(not locked(r2))` → `(not (locked r2))`, `handempty` →
/// `(handempty)`.
fn normalise_atom(a: &str) -> String {
    let a = a.trim().to_ascii_lowercase();
    if let Some(inner) = a.strip_prefix("(not ").and_then(|x| x.strip_suffix(')')) {
        return format!("(not {})", normalise_atom(inner));
    }
    match a.split_once('(') {
        Some((name, rest)) => {
            let args: Vec<&str> = rest
                .trim_end_matches(')')
                .split(',')
                .map(str::trim)
                .filter(|x| !x.is_empty())
                .collect();
            let mut w = vec![name.trim()];
            w.extend(args);
            format!("({})", w.join(" "))
        }
        None => format!("({a})"),
    }
}

/// Splits `on(b, a), clear(c)` at top-level commas.
fn split_atoms(list: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut depth = 0;
    let mut cur = String::new();
    for ch in list.chars() {
        match ch {
            '(' => depth += 1,
            ')' => depth -= 1,
            ',' if depth == 0 => {
                out.push(normalise_atom(&cur));
                cur.clear();
                continue;
            }
            _ => {}
        }
        cur.push(ch);
    }
    if !cur.trim().is_empty() {
        out.push(normalise_atom(&cur));
    }
    out
}

/// Whether the two verdicts agree: same validity, same failing step or goal failure, and the
/// atoms the reference lists (it prints at most 3 preconditions and 4 goals) are ours; when it
/// lists fewer than its cap, the lists are equal as sets.
fn agree(ours: &Verdict, theirs: &Verdict) -> Result<(), String> {
    fn listed(ours: &[String], theirs: &[String], cap: usize) -> Result<(), String> {
        let ours: Vec<&String> = ours.iter().filter(|a| a.starts_with('(')).collect();
        let missing: Vec<&String> = theirs.iter().filter(|a| !ours.contains(a)).collect();
        if !missing.is_empty() {
            return Err(format!("the reference lists {missing:?}, we list {ours:?}"));
        }
        if theirs.len() < cap && ours.len() != theirs.len() {
            return Err(format!("we list {ours:?}, the reference only {theirs:?}"));
        }
        Ok(())
    }
    match (ours, theirs) {
        (Verdict::Valid, Verdict::Valid) => Ok(()),
        (Verdict::Step(a, ua), Verdict::Step(b, ub)) if a == b => {
            // A type error: the reference stops at the structure check and lists no atoms.
            if ub.is_empty() {
                Ok(())
            } else {
                listed(ua, ub, 3)
            }
        }
        (Verdict::Goal(ga), Verdict::Goal(gb)) => listed(ga, gb, 4),
        _ => Err(format!("ours {ours:?} vs reference {theirs:?}")),
    }
}

#[test]
fn plahx_validate_agrees_with_the_reference_validator() {
    let Some(shared) = common::shared_dir() else {
        common::skip("../shared is absent: no reference validator to cross-check against");
        return;
    };
    let reference = match reference(&shared) {
        Ok(r) => r,
        Err(why) => {
            common::skip(&format!("the reference validator is unavailable: {why}"));
            return;
        }
    };
    let dir = tempfile::tempdir().unwrap();
    let insts = instances(&shared, dir.path());
    for i in &insts {
        assert!(
            i.problem.is_file(),
            "missing benchmark file {}",
            i.problem.display()
        );
    }

    // Plans and their corruptions, written to files.
    let mut cases: Vec<(usize, &'static str, PathBuf)> = Vec::new();
    for (k, inst) in insts.iter().enumerate() {
        let plan = find_plan(inst);
        assert!(!plan.is_empty(), "{}: empty plan", inst.name);
        let (task, _) = load_task(&inst.domain, &inst.problem).expect("the instance parses");
        for (kind, p) in variants(&task, &plan) {
            let file = dir
                .path()
                .join(format!("{}-{kind}.plan", inst.name.replace('/', "_")));
            std::fs::write(&file, plahx_core::plan::format_plan(&p)).unwrap();
            cases.push((k, kind, file));
        }
    }

    // Both validators on every case, on two threads (each with its own reference process).
    let results: Mutex<Vec<(usize, Verdict, Verdict, String)>> = Mutex::new(Vec::new());
    let reference_json: Mutex<Vec<(usize, i32, Value)>> = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for t in 0..2 {
            let (cases, insts, results, reference_json, reference) =
                (&cases, &insts, &results, &reference_json, &reference);
            scope.spawn(move || {
                let mine: Vec<usize> = (t..cases.len()).step_by(2).collect();
                let batch: Vec<(&Instance, &Path)> = mine
                    .iter()
                    .map(|&c| (&insts[cases[c].0], cases[c].2.as_path()))
                    .collect();
                let answers = reference_batch(reference, &batch);
                for (&c, (code, v)) in mine.iter().zip(answers) {
                    let o = ours(&insts[cases[c].0], &cases[c].2);
                    let t = theirs(code, &v);
                    let reason = v["reason"].as_str().unwrap_or("").to_string();
                    results.lock().unwrap().push((c, o, t, reason));
                    reference_json.lock().unwrap().push((c, code, v));
                }
            });
        }
    });
    let mut results = results.into_inner().unwrap();
    results.sort_by_key(|r| r.0);
    // The batch answers are those of the command line: check on a valid and an invalid plan.
    let reference_json = reference_json.into_inner().unwrap();
    for c in [0, 1] {
        let (_, code, v) = reference_json.iter().find(|r| r.0 == c).unwrap();
        let (cli_code, cli) = reference_cli(&reference, &insts[cases[c].0], &cases[c].2);
        assert_eq!(
            (cli_code, &cli["valid"], &cli["reason"]),
            (*code, &v["valid"], &v["reason"]),
            "validate-plan and its batch driver differ"
        );
    }

    let mut disagreements = Vec::new();
    let mut by_kind: std::collections::BTreeMap<&str, (usize, usize)> = Default::default();
    for (c, o, t, reason) in &results {
        let (k, kind, _) = &cases[*c];
        let e = by_kind.entry(kind).or_default();
        e.0 += 1;
        let verdict = match o {
            Verdict::Valid => "valid".to_string(),
            Verdict::Step(n, _) => format!("step {n}"),
            Verdict::Goal(_) => "goal".to_string(),
            Verdict::Other(x) => x.clone(),
        };
        match agree(o, t) {
            Ok(()) => {
                e.1 += 1;
                eprintln!("  agree     {:<38} {kind:<20} {verdict}", insts[*k].name);
            }
            Err(why) => {
                eprintln!("  DISAGREE  {:<38} {kind:<20} {why}", insts[*k].name);
                disagreements.push(format!(
                    "{} {kind}: {why} (reference: {reason})",
                    insts[*k].name
                ));
            }
        }
    }
    let valid = results.iter().filter(|r| r.1 == Verdict::Valid).count();
    eprintln!(
        "cross-check: {} plans on {} instances, {} agree ({valid} valid, {} invalid by our verdict)",
        results.len(),
        insts.len(),
        results.len() - disagreements.len(),
        results.len() - valid
    );
    for (kind, (n, ok)) in &by_kind {
        eprintln!("  {kind:<20} {ok}/{n}");
    }
    assert!(
        disagreements.is_empty(),
        "the validators disagree:\n{}",
        disagreements.join("\n")
    );
    // The corruptions exercise both outcomes: found plans are valid and most corruptions
    // are not (a swap of independent steps may stay valid).
    for (c, o, _, _) in &results {
        if cases[*c].1 == "found" {
            assert_eq!(*o, Verdict::Valid, "{}", insts[cases[*c].0].name);
        }
        if matches!(cases[*c].1, "last-cut" | "argument-wrong-type") {
            assert_ne!(
                *o,
                Verdict::Valid,
                "{} {}",
                insts[cases[*c].0].name,
                cases[*c].1
            );
        }
    }
    assert!(
        by_kind.get("argument-wrong-type").is_some_and(|x| x.0 >= 2),
        "the typed local instances produce wrong-type cases"
    );
}

/// Every plan `plahx plan` prints (PLAHX, A* and GBFS) passes `plahx validate`, on the small
/// instances of every benchmark set. Needs only `../shared/benchmarks`, not the tools.
#[test]
fn every_printed_plan_passes_plahx_validate() {
    let Some(shared) = common::shared_dir() else {
        common::skip("../shared is absent: no benchmark instances");
        return;
    };
    let b = shared.join("benchmarks");
    let mut insts: Vec<(PathBuf, PathBuf)> = Vec::new();
    let smallest = |dir: &Path, n: usize| -> Vec<PathBuf> {
        let mut v: Vec<(u64, PathBuf)> = std::fs::read_dir(dir)
            .map(|rd| {
                rd.filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| {
                        p.extension().is_some_and(|e| e == "pddl")
                            && !p.file_name().unwrap().to_string_lossy().contains("domain")
                    })
                    .map(|p| (std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0), p))
                    .collect()
            })
            .unwrap_or_default();
        v.sort();
        v.into_iter().take(n).map(|(_, p)| p).collect()
    };
    // logistics98's third smallest (prob33) takes A* minutes in a debug build: two only.
    for (dir, n) in [
        ("blocks", 3),
        ("gripper", 3),
        ("logistics00", 3),
        ("logistics98", 2),
        ("depot", 3),
        ("miconic", 3),
    ] {
        let d = b.join("ipc/downward-benchmarks").join(dir);
        for p in smallest(&d, n) {
            insts.push((d.join("domain.pddl"), p));
        }
    }
    let hanoi = b.join("ipc/classical-domains/classical/hanoi");
    for p in smallest(&hanoi, 3) {
        insts.push((hanoi.join("domain.pddl"), p));
    }
    let pb = b.join("planbench/plan-bench/instances/blocksworld");
    for set in ["generated_basic", "generated_basic_3"] {
        for p in smallest(&pb.join(set), 3) {
            insts.push((pb.join("generated_domain.pddl"), p));
        }
    }
    let gym = b.join("pddlgym").join("pddl");
    for d in [
        "blocks",
        "blocks_operator_actions",
        "generated_blocks",
        "gripper",
        "hanoi",
        "hanoi_operator_actions",
        "onearmedgripper",
        "rearrangement",
        "doors",
    ] {
        for p in smallest(&gym.join(d), 2) {
            insts.push((gym.join(format!("{d}.pddl")), p));
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let next = AtomicUsize::new(0);
    let outcome: Mutex<(usize, usize, Vec<String>)> = Mutex::new((0, 0, Vec::new()));
    std::thread::scope(|scope| {
        for t in 0..2 {
            let (insts, next, outcome, dir) = (&insts, &next, &outcome, dir.path());
            scope.spawn(move || loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some((d, p)) = insts.get(i / 3) else {
                    break;
                };
                let planner = ["plahx", "astar", "gbfs"][i % 3];
                let out = run(&plan_args(
                    d,
                    p,
                    &["--planner", planner, "--time-limit", "30"],
                ));
                let label = format!("{} {planner}", p.display());
                match code(&out) {
                    0 => {
                        let file = dir.join(format!("{t}-{i}.plan"));
                        std::fs::write(&file, &out.stdout).unwrap();
                        let v = run(&["validate", "-d", s(d), "-p", s(p), "--plan", s(&file)]);
                        let mut o = outcome.lock().unwrap();
                        o.0 += 1;
                        if code(&v) != 0 {
                            o.2.push(format!(
                                "{label}: {}",
                                String::from_utf8_lossy(&v.stdout).trim()
                            ));
                        }
                    }
                    // Proved unsolvable (PDDLGym doors problem01/02, which Fast Downward
                    // also proves unsolvable) or out of time: nothing printed to check.
                    c @ (10 | 23) => {
                        eprintln!("  no plan (exit {c}): {label}");
                        outcome.lock().unwrap().1 += 1
                    }
                    c => outcome
                        .lock()
                        .unwrap()
                        .2
                        .push(format!("{label}: exit {c}: {}", common::stderr(&out))),
                }
            });
        }
    });
    let (solved, unsolved, failures) = outcome.into_inner().unwrap();
    eprintln!(
        "{} instances x 3 planners: {solved} plans printed and validated, {unsolved} without a plan",
        insts.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(solved >= insts.len(), "most runs find a plan: {solved}");
}
