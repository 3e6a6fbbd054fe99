//! The `overhead`, `speedup` and `bound` sections: whole `plahx plan` runs, started the way a
//! user starts them, in one process and against local clusters of one and of two workers.
//!
//! Setups, each run `--repeats` times on the same task and configuration:
//! - `in-process`: `plahx plan … --threads 1`, the baseline of every ratio;
//! - `in-process, 2 threads`: the same islands on a rayon pool of two (what one process gets
//!   out of this machine's two cores, beside the cluster's figure);
//! - `cluster, 1 worker` and `cluster, 2 workers`: `plahx plan … --cluster URL` against a
//!   coordinator with one or two single-threaded workers over `--transport`.
//!
//! Every run is timed from spawn to exit (parsing, grounding, transfer, validation and
//! process start included: what a user waits for), and its plan and archive are compared
//! with the in-process run's, since lockstep must not change the result. Overhead is
//! cluster-1 / in-process (target ≤ 1.10), speedup is cluster-1 / cluster-2 (target ≥ 1.7),
//! and bound propagation is read from the two-worker runs' `cluster.bound_propagation_ms`.

use super::{ClusterArgs, Percentiles};
use crate::cli::cluster::LocalCluster;
use serde::Serialize;
use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Instant;

/// The default workload: a fixed amount of population work (no early stop, fixed budgets),
/// on the bundled 10-ball gripper: about 14 s in one release process here, long enough that
/// start-up does not decide the ratios.
pub(super) const LONG_RUN: &str = "\
population = 64
islands = 4
migrate_every = 2
seed = 1
generations = 8
stop_after = 1000000
stop_at_optimum = false
stall_generations = 0
polish_expansions = 0
fallback = false
effort = \"fixed\"
local_expansions = 20000
population_expansions = 0
";

/// Which setups the chosen sections need.
#[derive(Default, Clone, Copy)]
pub struct Needs {
    pub overhead: bool,
    pub speedup: bool,
    pub bound: bool,
}

/// The three sections' results.
#[derive(Serialize)]
pub struct Runs {
    task: String,
    config: String,
    transport: String,
    repeats: usize,
    setups: Vec<Setup>,
    #[serde(skip_serializing_if = "Option::is_none")]
    overhead: Option<Ratio>,
    #[serde(skip_serializing_if = "Option::is_none")]
    speedup: Option<Ratio>,
    #[serde(skip_serializing_if = "Option::is_none")]
    bound_propagation: Option<BoundPropagation>,
}

#[derive(Serialize)]
struct Setup {
    setup: &'static str,
    workers: usize,
    threads: usize,
    /// Wall seconds of each repeat, spawn to exit.
    wall_seconds: Vec<f64>,
    median_seconds: f64,
    /// Plan and archive equal the in-process run's (times aside).
    same_result: bool,
    plan_length: Option<usize>,
    generations: Option<u64>,
    /// The coordinator's barrier wait, median over repeats (cluster setups).
    barrier_wait_seconds: Option<f64>,
    /// Generation messages per channel, of the last repeat (cluster setups).
    frames: Option<Value>,
    #[serde(skip)]
    bound_ms: Vec<f64>,
}

#[derive(Serialize)]
struct Ratio {
    value: f64,
    target: f64,
    met: bool,
    of: &'static str,
}

#[derive(Serialize)]
struct BoundPropagation {
    /// Milliseconds from the report with a cheaper plan reaching the coordinator to the
    /// lowered bound leaving for the other worker.
    millis: Option<Percentiles>,
    /// The median barrier wait per generation, for comparison (ms): in lockstep, a bound
    /// waits for the rest of its generation.
    barrier_wait_per_generation_ms: Option<f64>,
}

pub fn measure(args: &ClusterArgs, needs: Needs) -> Result<Runs, String> {
    let scratch = tempfile::tempdir().map_err(|e| format!("temporary directory: {e}"))?;
    let config = match &args.run_config {
        Some(f) => f.clone(),
        None => {
            let f = scratch.path().join("long-run.toml");
            std::fs::write(&f, LONG_RUN).map_err(|e| format!("{}: {e}", f.display()))?;
            f
        }
    };
    let task = args.task.plan_args();
    let plan = PlanCommand {
        task: task.clone(),
        config: config.clone(),
    };
    let mut setups = Vec::new();
    eprintln!("bench cluster: in-process runs ({} repeats)", args.repeats);
    let baseline = plan.repeat(args.repeats, 1, None)?;
    let reference = baseline.outcome.clone();
    setups.push(baseline.setup("in-process", 0, 1, &reference));
    if needs.speedup {
        let two = plan.repeat(args.repeats, 2, None)?;
        setups.push(two.setup("in-process, 2 threads", 0, 2, &reference));
    }
    if needs.overhead || needs.speedup {
        eprintln!("bench cluster: 1-worker runs");
        let one = plan.repeat(args.repeats, 1, Some((1, &args.transport)))?;
        setups.push(one.setup("cluster, 1 worker", 1, 1, &reference));
    }
    if needs.speedup || needs.bound {
        eprintln!("bench cluster: 2-worker runs");
        let two = plan.repeat(args.repeats, 1, Some((2, &args.transport)))?;
        setups.push(two.setup("cluster, 2 workers", 2, 1, &reference));
    }
    let median = |name: &str| {
        setups
            .iter()
            .find(|s| s.setup == name)
            .map(|s| s.median_seconds)
    };
    let ratio = |value: f64, target: f64, at_most: bool, of| Ratio {
        value,
        target,
        met: if at_most {
            value <= target
        } else {
            value >= target
        },
        of,
    };
    let overhead = match (
        needs.overhead,
        median("cluster, 1 worker"),
        median("in-process"),
    ) {
        (true, Some(c), Some(p)) => Some(ratio(c / p, 1.10, true, "cluster 1 worker / in-process")),
        _ => None,
    };
    let speedup = match (
        needs.speedup,
        median("cluster, 1 worker"),
        median("cluster, 2 workers"),
    ) {
        (true, Some(one), Some(two)) => Some(ratio(one / two, 1.7, false, "1 worker / 2 workers")),
        _ => None,
    };
    let bound_propagation = needs.bound.then(|| bound_propagation(&setups));
    Ok(Runs {
        task: args.task.to_string(),
        config: args
            .run_config
            .as_ref()
            .map_or_else(|| LONG_RUN.to_string(), |f| f.display().to_string()),
        transport: args.transport.clone(),
        repeats: args.repeats,
        setups,
        overhead,
        speedup,
        bound_propagation,
    })
}

fn bound_propagation(setups: &[Setup]) -> BoundPropagation {
    let two = setups.iter().find(|s| s.setup == "cluster, 2 workers");
    let samples: Vec<f64> = two.map(|s| s.bound_ms.clone()).unwrap_or_default();
    let per_generation = two.and_then(|s| {
        Some(s.barrier_wait_seconds? * 1e3 / s.generations.filter(|&g| g > 0)? as f64)
    });
    BoundPropagation {
        millis: (!samples.is_empty()).then(|| Percentiles::of(samples)),
        barrier_wait_per_generation_ms: per_generation,
    }
}

struct PlanCommand {
    task: Vec<String>,
    config: PathBuf,
}

/// One setup's repeats.
struct Repeats {
    wall: Vec<f64>,
    outcome: Value,
    last: Value,
    barrier: Vec<f64>,
    bound_ms: Vec<f64>,
}

impl PlanCommand {
    /// Runs the plan `repeats` times, in this process's child or (with `cluster`: workers and
    /// transport) against a fresh local cluster each time: a coordinator answers a job it
    /// has finished from its journal, and a fresh one also starts every repeat cold.
    fn repeat(
        &self,
        repeats: usize,
        threads: usize,
        cluster: Option<(usize, &str)>,
    ) -> Result<Repeats, String> {
        let mut r = Repeats {
            wall: Vec::new(),
            outcome: Value::Null,
            last: Value::Null,
            barrier: Vec::new(),
            bound_ms: Vec::new(),
        };
        for _ in 0..repeats.max(1) {
            let local = match cluster {
                Some((workers, transport)) => {
                    Some(LocalCluster::start(workers, transport, 1, None)?)
                }
                None => None,
            };
            let (seconds, json) = self.run_once(threads, local.as_ref().map(|c| c.url.as_str()))?;
            drop(local);
            r.wall.push(seconds);
            r.outcome = outcome(&json);
            if let Some(b) = json["cluster"]["barrier_wait_seconds"].as_f64() {
                r.barrier.push(b);
            }
            if let Some(ms) = json["cluster"]["bound_propagation_ms"].as_array() {
                r.bound_ms.extend(ms.iter().filter_map(Value::as_f64));
            }
            r.last = json;
        }
        Ok(r)
    }

    fn run_once(&self, threads: usize, url: Option<&str>) -> Result<(f64, Value), String> {
        let exe = std::env::current_exe().map_err(|e| format!("this executable: {e}"))?;
        let mut cmd = Command::new(exe);
        cmd.arg("plan")
            .args(&self.task)
            .arg("--config")
            .arg(&self.config)
            .args(["--threads", &threads.to_string(), "--json"])
            .stdin(Stdio::null())
            .stderr(Stdio::inherit());
        if let Some(url) = url {
            cmd.args(["--cluster", url]);
        }
        let started = Instant::now();
        let out = cmd.output().map_err(|e| format!("plahx plan: {e}"))?;
        let seconds = started.elapsed().as_secs_f64();
        if !out.status.success() {
            return Err(format!("plahx plan exited with {}", out.status));
        }
        let json: Value = serde_json::from_slice(&out.stdout)
            .map_err(|e| format!("plahx plan printed no JSON report: {e}"))?;
        Ok((seconds, json))
    }
}

impl Repeats {
    fn setup(
        &self,
        name: &'static str,
        workers: usize,
        threads: usize,
        reference: &Value,
    ) -> Setup {
        Setup {
            setup: name,
            workers,
            threads,
            wall_seconds: self.wall.clone(),
            median_seconds: median(&self.wall),
            same_result: &self.outcome == reference,
            plan_length: self.last["plan"].as_array().map(Vec::len),
            generations: self.last["plahx"]["generations"].as_u64(),
            barrier_wait_seconds: (!self.barrier.is_empty()).then(|| median(&self.barrier)),
            frames: (workers > 0).then(|| self.last["cluster"]["frames"].clone()),
            bound_ms: self.bound_ms.clone(),
        }
    }
}

/// The plan and the archive with every time removed: what lockstep promises to keep.
fn outcome(v: &Value) -> Value {
    let mut p = v["plahx"].clone();
    for k in ["cpu_seconds", "seconds"] {
        p[k] = Value::Null;
    }
    for list in ["archive", "f_global"] {
        if let Some(items) = p[list].as_array_mut() {
            for item in items {
                item["seconds"] = Value::Null;
            }
        }
    }
    serde_json::json!({ "plan": v["plan"], "status": v["status"], "plahx": p })
}

fn median(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => (v[n / 2 - 1] + v[n / 2]) / 2.0,
    }
}

impl Runs {
    pub fn print(&self) {
        println!(
            "whole runs: {} over {}, {} repeats (wall seconds, spawn to exit)",
            self.task, self.transport, self.repeats
        );
        println!(
            "  {:<22} {:>9} {:>7} {:>7} {:>9} {:>12}  frames",
            "setup", "median s", "same", "length", "gens", "barrier s"
        );
        for s in &self.setups {
            println!(
                "  {:<22} {:>9.3} {:>7} {:>7} {:>9} {:>12}  {}",
                s.setup,
                s.median_seconds,
                if s.same_result { "yes" } else { "NO" },
                s.plan_length.map_or("-".into(), |l| l.to_string()),
                s.generations.map_or("-".into(), |g| g.to_string()),
                s.barrier_wait_seconds
                    .map_or("-".into(), |b| format!("{b:.3}")),
                s.frames.as_ref().map_or("-".into(), Value::to_string),
            );
        }
        for (name, r) in [("overhead", &self.overhead), ("speedup", &self.speedup)] {
            if let Some(r) = r {
                println!(
                    "  {name}: {:.3}× ({}), target {} {:.2}: {}",
                    r.value,
                    r.of,
                    if name == "overhead" { "≤" } else { "≥" },
                    r.target,
                    if r.met { "met" } else { "missed" }
                );
            }
        }
        if let Some(b) = &self.bound_propagation {
            match &b.millis {
                Some(p) => println!(
                    "  bound propagation (2 workers): p50 {:.2} ms, p99 {:.2} ms over {} samples; \
                     barrier wait per generation {}",
                    p.p50,
                    p.p99,
                    p.n,
                    b.barrier_wait_per_generation_ms
                        .map_or("-".into(), |w| format!("{w:.2} ms"))
                ),
                None => println!(
                    "  bound propagation: no plan improved the bound on the other worker's side"
                ),
            }
        }
    }
}
