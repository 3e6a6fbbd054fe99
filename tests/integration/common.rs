//! Helpers shared by the integration tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `plahx` binary built for these tests.
pub fn plahx() -> Command {
    Command::new(env!("CARGO_BIN_EXE_plahx"))
}

/// Runs `plahx` with `args`, returning its output.
/// `plan -d DOMAIN -p PROBLEM` and then `extra`: the arguments most tests give [`run`].
pub fn plan_args<'a>(domain: &'a Path, problem: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let path = |p: &'a Path| p.to_str().expect("test paths are UTF-8");
    let mut args = vec!["plan", "-d", path(domain), "-p", path(problem)];
    args.extend_from_slice(extra);
    args
}

pub fn run(args: &[&str]) -> Output {
    plahx().args(args).output().expect("plahx runs")
}

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `../shared` beside the checkout (or `$PLAHX_SHARED`), if present. Tests that need the
/// reference material call [`skip`] when it is absent.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("PLAHX_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join("..").join("shared"));
    dir.join("README.md").is_file().then_some(dir)
}

/// Prints why a test does nothing (visible with `--nocapture` and in nextest output).
pub fn skip(reason: &str) {
    eprintln!("SKIPPED: {reason}");
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write test file");
    p
}

/// The bundled PlanBench blocksworld example (MIT): `(domain, problem)` paths in the repo.
pub fn example_blocksworld() -> (PathBuf, PathBuf) {
    let dir = repo().join("examples").join("planbench-blocksworld");
    (dir.join("domain.pddl"), dir.join("instance-497.pddl"))
}

/// Parses standard output as one JSON object.
pub fn json(out: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "stdout is not one JSON object ({e}):\n{text}\nstderr:\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// The exit code (panics when the process was killed by a signal).
pub fn code(out: &Output) -> i32 {
    out.status.code().unwrap_or_else(|| {
        panic!(
            "killed by a signal; stderr:\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// Standard error as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// An untyped STRIPS gripper domain (two rooms, two grippers), written for these tests.
pub const GRIPPER_DOMAIN: &str = "\
(define (domain gripper-strips)
  (:requirements :strips)
  (:predicates (room ?r) (ball ?b) (gripper ?g) (at-robby ?r) (at ?b ?r) (free ?g)
               (carry ?o ?g))
  (:action move :parameters (?from ?to)
    :precondition (and (room ?from) (room ?to) (at-robby ?from))
    :effect (and (at-robby ?to) (not (at-robby ?from))))
  (:action pick :parameters (?obj ?room ?gripper)
    :precondition (and (ball ?obj) (room ?room) (gripper ?gripper) (at ?obj ?room)
                       (at-robby ?room) (free ?gripper))
    :effect (and (carry ?obj ?gripper) (not (at ?obj ?room)) (not (free ?gripper))))
  (:action drop :parameters (?obj ?room ?gripper)
    :precondition (and (ball ?obj) (room ?room) (gripper ?gripper) (carry ?obj ?gripper)
                       (at-robby ?room))
    :effect (and (at ?obj ?room) (free ?gripper) (not (carry ?obj ?gripper)))))
";

/// A gripper problem moving `balls` balls from `rooma` to `roomb`: A* with hFF needs far
/// more than a few hundred expansions from about 8 balls on.
pub fn gripper_problem(balls: usize) -> String {
    let names: Vec<String> = (0..balls).map(|i| format!("b{i}")).collect();
    let init: Vec<String> = names
        .iter()
        .map(|b| format!("(ball {b}) (at {b} rooma)"))
        .collect();
    let goal: Vec<String> = names.iter().map(|b| format!("(at {b} roomb)")).collect();
    format!(
        "(define (problem gripper-{balls}) (:domain gripper-strips)\n  (:objects rooma roomb left right {})\n  (:init (room rooma) (room roomb) (gripper left) (gripper right) (at-robby rooma)\n         (free left) (free right) {})\n  (:goal (and {})))\n",
        names.join(" "),
        init.join(" "),
        goal.join(" ")
    )
}
