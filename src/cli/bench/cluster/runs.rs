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
    speedup_without_stealing: Option<Ratio>,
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
    /// Searches lent between workers, median over repeats (cluster setups).
    searches_lent: Option<f64>,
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
    // Each repeat runs every setup once, in turn, so that the host's drift falls on all of
    // them alike.
    let mut kinds = vec![Kind::new("in-process", 0, 1)];
    if needs.speedup {
        kinds.push(Kind::new("in-process, 2 threads", 0, 2));
    }
    if needs.overhead || needs.speedup {
        kinds.push(Kind::new("cluster, 1 worker", 1, 1));
    }
    if needs.speedup || needs.bound {
        kinds.push(Kind::new("cluster, 2 workers", 2, 1));
    }
    if needs.speedup {
        kinds.push(Kind {
            steal: false,
            ..Kind::new("cluster, 2 workers, no stealing", 2, 1)
        });
    }
    let mut runs: Vec<Repeats> = kinds.iter().map(|_| Repeats::default()).collect();
    for round in 1..=args.repeats.max(1) {
        eprintln!(
            "bench cluster: whole runs, round {round} of {}",
            args.repeats.max(1)
        );
        for (kind, r) in kinds.iter().zip(runs.iter_mut()) {
            plan.run_into(kind, &args.transport, r)?;
        }
    }
    let reference = runs[0].outcome.clone();
    let setups: Vec<Setup> = kinds
        .iter()
        .zip(&runs)
        .map(|(k, r)| r.setup(k, &reference))
        .collect();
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
    let speedup_without_stealing = match (
        needs.speedup,
        median("cluster, 1 worker"),
        median("cluster, 2 workers, no stealing"),
    ) {
        (true, Some(one), Some(two)) => Some(ratio(
            one / two,
            1.7,
            false,
            "1 worker / 2 workers without stealing",
        )),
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
        speedup_without_stealing,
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

/// One setup: where the plan runs.
struct Kind {
    name: &'static str,
    /// 0: in-process.
    workers: usize,
    threads: usize,
    /// Search lending on (the coordinator's default).
    steal: bool,
}

impl Kind {
    fn new(name: &'static str, workers: usize, threads: usize) -> Kind {
        Kind {
            name,
            workers,
            threads,
            steal: true,
        }
    }
}

/// One setup's repeats.
#[derive(Default)]
struct Repeats {
    wall: Vec<f64>,
    outcome: Value,
    last: Value,
    barrier: Vec<f64>,
    lent: Vec<f64>,
    bound_ms: Vec<f64>,
}

impl PlanCommand {
    /// Runs the plan once as `kind` says, in this process's child or against a fresh local
    /// cluster (a coordinator answers a job it has finished from its journal, and a fresh
    /// one also starts every repeat cold), and adds the run to `r`.
    fn run_into(&self, kind: &Kind, transport: &str, r: &mut Repeats) -> Result<(), String> {
        let local = match kind.workers {
            0 => None,
            n => {
                let flags: &[&str] = if kind.steal { &[] } else { &["--no-steal"] };
                Some(LocalCluster::start_with(n, transport, 1, None, flags)?)
            }
        };
        let (seconds, json) =
            self.run_once(kind.threads, local.as_ref().map(|c| c.url.as_str()))?;
        drop(local);
        r.wall.push(seconds);
        r.outcome = outcome(&json);
        if let Some(b) = json["cluster"]["barrier_wait_seconds"].as_f64() {
            r.barrier.push(b);
        }
        if let Some(n) = json["cluster"]["searches_lent"].as_f64() {
            r.lent.push(n);
        }
        if let Some(ms) = json["cluster"]["bound_propagation_ms"].as_array() {
            r.bound_ms.extend(ms.iter().filter_map(Value::as_f64));
        }
        r.last = json;
        Ok(())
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
    fn setup(&self, kind: &Kind, reference: &Value) -> Setup {
        let workers = kind.workers;
        Setup {
            setup: kind.name,
            workers,
            threads: kind.threads,
            wall_seconds: self.wall.clone(),
            median_seconds: median(&self.wall),
            same_result: &self.outcome == reference,
            plan_length: self.last["plan"].as_array().map(Vec::len),
            generations: self.last["plahx"]["generations"].as_u64(),
            barrier_wait_seconds: (!self.barrier.is_empty()).then(|| median(&self.barrier)),
            frames: (workers > 0).then(|| self.last["cluster"]["frames"].clone()),
            searches_lent: (!self.lent.is_empty()).then(|| median(&self.lent)),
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
            "  {:<32} {:>9} {:>5} {:>7} {:>5} {:>10} {:>6}  frames",
            "setup", "median s", "same", "length", "gens", "barrier s", "lent"
        );
        for s in &self.setups {
            println!(
                "  {:<32} {:>9.3} {:>5} {:>7} {:>5} {:>10} {:>6}  {}",
                s.setup,
                s.median_seconds,
                if s.same_result { "yes" } else { "NO" },
                s.plan_length.map_or("-".into(), |l| l.to_string()),
                s.generations.map_or("-".into(), |g| g.to_string()),
                s.barrier_wait_seconds
                    .map_or("-".into(), |b| format!("{b:.3}")),
                s.searches_lent.map_or("-".into(), |n| format!("{n:.0}")),
                s.frames.as_ref().map_or("-".into(), Value::to_string),
            );
        }
        for (name, r) in [
            ("overhead", &self.overhead),
            ("speedup", &self.speedup),
            ("speedup without stealing", &self.speedup_without_stealing),
        ] {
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
