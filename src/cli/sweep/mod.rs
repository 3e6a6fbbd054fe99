//! `plahx sweep --spec FILE.toml --out DIR`: the experiment engine. It expands the spec into
//! jobs ([`spec`]), skips the ones `DIR/results*.jsonl` already holds ([`results`]), and runs
//! the rest as cluster jobs: on the coordinator at `--cluster URL`, or on a single-machine
//! cluster it starts itself (`--workers N`, the same daemons as `plahx cluster`). A few
//! submitter threads keep the coordinator's queue fed (each waits for its job's result); each
//! result is appended to the results file as it arrives. Ctrl-C cancels the running jobs, keeps
//! the finished ones and exits with 130; the next run picks up where this one stopped.
//!
//! `bench sweep` and `bench planners` are specs run by this engine ([`run_spec`]).

pub mod progress;
pub mod results;
pub mod spec;

use super::client::{submit_as, ClusterError};
use super::cluster::LocalCluster;
use super::Exit;
use clap::Args;
use plahx_proto::v1;
use results::{ResultLine, Writer};
use spec::{Instance, Job, Spec};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::{mpsc, Arc, Mutex};
use std::time::Instant;

#[derive(Args, Debug)]
#[command(after_help = "\
Example:
  plahx sweep --spec experiments/npop-scaling.toml --out runs/npop --workers 2
  plahx report runs/npop

The spec (TOML): bench = [\"DIR\", …] with instances = N, problems = [{ domain = \"…\", \
problems = \"glob\" }], [[generate]] domain/count/seed, planners = [\"plahx\", \"astar\", \
\"gbfs\", \"fd-lama-first\", …], seeds, time_limit, heuristic, spread, [plahx] base keys, \
[grid] PlahxConfig keys → lists (the cross product runs). See experiments/ for examples.

DIR/results.jsonl gets one JSON line per finished job (appended and flushed as each \
finishes). Running the same command again skips finished jobs; failed jobs are recorded with \
their reason (rerun them with --retry-failed).")]
pub struct SweepArgs {
    /// The sweep's spec (TOML); relative paths in it are taken from its directory.
    #[arg(long, value_name = "FILE")]
    spec: PathBuf,
    /// Where results.jsonl (and generated instances) go.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    #[command(flatten)]
    target: Target,
    /// Fast Downward's driver (fast-downward.py) for fd-* planners [default: $FAST_DOWNWARD,
    /// else the up-fast-downward Python package]. Workers started here inherit it.
    #[arg(long, value_name = "PATH")]
    fast_downward: Option<PathBuf>,
    /// Run only the jobs of shard K of N (K in 0..N), writing results.K-of-N.jsonl: one
    /// element of a Slurm job array.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Override the spec's `instances` (the first N of each set): a quick look at a big spec.
    #[arg(long, value_name = "N")]
    instances: Option<usize>,
    /// Override the spec's seeds, e.g. `--seeds 0` (job ids stay those of the full spec).
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    seeds: Option<Vec<u64>>,
    /// Override the spec's time_limit (seconds per job); the job ids change with it.
    #[arg(long, value_name = "S")]
    time_limit: Option<f64>,
    /// Run jobs recorded as failed (errors, internal errors) again.
    #[arg(long)]
    retry_failed: bool,
    /// Print the jobs (one JSON line each) and exit without running them.
    #[arg(long)]
    list: bool,
    /// Print one JSON summary object on stdout at the end.
    #[arg(long)]
    json: bool,
}

/// Where jobs run.
#[derive(Args, Debug, Clone)]
pub struct Target {
    /// Submit to the coordinator at URL (its workers run the jobs).
    #[arg(long, value_name = "URL", conflicts_with = "workers")]
    pub cluster: Option<String>,
    /// File whose first line is the cluster's token (with --cluster).
    #[arg(long, value_name = "FILE", requires = "cluster")]
    pub token_file: Option<PathBuf>,
    /// Start a single-machine cluster of N workers [default: one per core].
    #[arg(long, value_name = "N")]
    pub workers: Option<usize>,
    /// Generation messages of the workers started here: shm or grpc.
    #[arg(long, default_value = "shm", value_parser = ["grpc", "shm"])]
    pub transport: String,
    /// Jobs submitted at once [default: twice the workers].
    #[arg(long, value_name = "N")]
    pub in_flight: Option<usize>,
}

/// What a finished sweep reports.
#[derive(serde::Serialize, Debug, Default)]
pub struct Summary {
    pub jobs: usize,
    pub skipped: usize,
    pub ran: usize,
    pub solved: usize,
    pub not_solved: usize,
    pub workers: usize,
    pub wall_seconds: f64,
    pub interrupted: bool,
    pub results: PathBuf,
}

pub fn run(a: SweepArgs) -> Exit {
    let mut spec = match Spec::read(&a.spec) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::InputError;
        }
    };
    if let Some(n) = a.instances {
        spec.instances = Some(n);
    }
    if let Some(t) = a.time_limit {
        spec.time_limit = t;
    }
    if let Some(seeds) = &a.seeds {
        spec.seeds = seeds.clone();
    }
    let shard = match a.shard.as_deref().map(parse_shard).transpose() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: --shard: {e}");
            return Exit::InputError;
        }
    };
    let base = a.spec.parent().unwrap_or(Path::new(".")).to_path_buf();
    let options = Options {
        target: a.target.clone(),
        fast_downward: a.fast_downward.clone(),
        shard,
        retry_failed: a.retry_failed,
        list: a.list,
        quiet: false,
    };
    if let Err(e) = std::fs::create_dir_all(&a.out) {
        eprintln!("error: cannot create {}: {e}", a.out.display());
        return Exit::Failure;
    }
    // Keep the spec beside its results (the report's title and provenance).
    let _ = std::fs::copy(&a.spec, a.out.join("spec.toml"));
    match run_spec(&spec, &base, &a.out, &options) {
        Ok(s) => {
            if a.json {
                println!(
                    "{}",
                    serde_json::to_string(&s).expect("summaries serialise")
                );
            }
            if s.interrupted {
                Exit::Interrupted
            } else {
                Exit::Success
            }
        }
        Err(SweepError::Input(e)) => {
            eprintln!("error: {e}");
            Exit::InputError
        }
        Err(SweepError::Run(e)) => {
            eprintln!("error: sweep: {e}");
            Exit::Failure
        }
    }
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| format!("`{s}`: expected K/N"))?;
    let k: usize = k
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: K is not a number"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: N is not a number"))?;
    if n == 0 || k >= n {
        return Err(format!("`{s}`: need 0 ≤ K < N"));
    }
    Ok((k, n))
}

/// How [`run_spec`] runs.
#[derive(Debug, Clone)]
pub struct Options {
    pub target: Target,
    pub fast_downward: Option<PathBuf>,
    pub shard: Option<(usize, usize)>,
    pub retry_failed: bool,
    pub list: bool,
    pub quiet: bool,
}

pub enum SweepError {
    Input(String),
    Run(String),
}

/// Runs a spec's unfinished jobs into `out` (the engine behind `sweep` and the benches).
pub fn run_spec(spec: &Spec, base: &Path, out: &Path, o: &Options) -> Result<Summary, SweepError> {
    let started = Instant::now();
    std::fs::create_dir_all(out)
        .map_err(|e| SweepError::Run(format!("cannot create {}: {e}", out.display())))?;
    spec.check("the spec")
        .map_err(|e| SweepError::Input(e.to_string()))?;
    if let (Some(title), false) = (&spec.title, out.join("spec.toml").exists()) {
        // The report's title, for specs built in memory (the benches).
        let mut t = toml::Table::new();
        t.insert("title".into(), title.clone().into());
        let _ = std::fs::write(
            out.join("spec.toml"),
            toml::to_string(&t).unwrap_or_default(),
        );
    }
    let instances =
        spec::instances(spec, base, &out.join("generated")).map_err(SweepError::Input)?;
    let mut jobs = spec::expand(spec, &instances);
    if let Some((k, n)) = o.shard {
        jobs = jobs
            .into_iter()
            .enumerate()
            .filter(|(i, _)| i % n == k)
            .map(|(_, j)| j)
            .collect();
    }
    let total = jobs.len();
    if o.list {
        for j in &jobs {
            let inst = &instances[j.instance];
            println!(
                "{}",
                serde_json::json!({"job": j.id, "group": inst.group, "instance": inst.name,
                    "planner": j.planner, "params": j.params, "seed": j.seed})
            );
        }
        return Ok(Summary {
            jobs: total,
            ..Summary::default()
        });
    }
    let results_path = out.join(match o.shard {
        Some((k, n)) => format!("results.{k}-of-{n}.jsonl"),
        None => "results.jsonl".to_string(),
    });
    let done = if o.retry_failed {
        results::read_all(out)
            .map_err(SweepError::Input)?
            .into_iter()
            .filter(|r| {
                r.status == "solved"
                    || (r.is_final() && r.status != "error" && r.status != "internal_error")
            })
            .map(|r| r.job)
            .collect()
    } else {
        results::finished(out).map_err(SweepError::Input)?
    };
    let mut todo: Vec<Job> = jobs.into_iter().filter(|j| !done.contains(&j.id)).collect();
    largest_first(&mut todo, &instances);
    let skipped = total - todo.len();
    let say = |s: String| {
        if !o.quiet {
            eprintln!("{s}")
        }
    };
    say(format!(
        "sweep: {} instances, {total} jobs, {skipped} finished before, {} to run",
        instances.len(),
        todo.len()
    ));
    let mut summary = Summary {
        jobs: total,
        skipped,
        results: results_path.clone(),
        ..Summary::default()
    };
    if todo.is_empty() {
        return Ok(summary);
    }
    if todo.iter().any(|j| j.planner.starts_with("fd-")) {
        prepare_fast_downward(o, &say)?;
    }
    let cancel = super::interrupt_flag();
    let mut local = None;
    let (url, token) = match &o.target.cluster {
        Some(url) => {
            let token = match &o.target.token_file {
                Some(f) => Some(
                    plahx_proto::grpc::Token::from_file(f)
                        .map_err(|e| SweepError::Input(e.to_string()))?,
                ),
                None => None,
            };
            (url.clone(), token)
        }
        None => {
            let n = o
                .target
                .workers
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            if n == 0 {
                return Err(SweepError::Input("--workers must be at least 1".into()));
            }
            // The state directory sits beside the results: a restarted coordinator there
            // returns journaled results of jobs it finished but this process never heard of.
            let state = out.join(match o.shard {
                // Shards of a job array run side by side: one journal each.
                Some((k, n)) => format!("state.{k}-of-{n}"),
                None => "state".to_string(),
            });
            let c = LocalCluster::start(n, &o.target.transport, 1, Some(&state))
                .map_err(SweepError::Run)?;
            say(format!(
                "sweep: started a coordinator at {} with {n} workers",
                c.url
            ));
            let url = c.url.clone();
            local = Some(c);
            (url, None)
        }
    };
    summary.workers = worker_count(&url, token.clone()).map_err(SweepError::Run)?;
    let in_flight = o
        .target
        .in_flight
        .unwrap_or(2 * summary.workers.max(1))
        .max(1);
    let mut writer = Writer::open(&results_path).map_err(SweepError::Run)?;
    let mut progress = progress::Progress::new(todo.len(), o.quiet);
    let queue = Arc::new(Mutex::new(
        todo.into_iter().collect::<std::collections::VecDeque<_>>(),
    ));
    let instances = Arc::new(instances);
    let (tx, rx) = mpsc::channel::<Event>();
    let mut threads = Vec::new();
    for _ in 0..in_flight {
        let (queue, instances, tx, cancel) =
            (queue.clone(), instances.clone(), tx.clone(), cancel.clone());
        let (url, token, time_limit, heuristic, spread) = (
            url.clone(),
            token.clone(),
            spec.time_limit,
            spec.heuristic.clone(),
            spec.spread.clone(),
        );
        threads.push(std::thread::spawn(move || loop {
            if cancel.load(Ordering::Relaxed) {
                return;
            }
            let Some(job) = queue.lock().expect("queue lock").pop_front() else {
                return;
            };
            let inst = &instances[job.instance];
            let _ = tx.send(Event::Started);
            let spec = job_spec(&job, inst, time_limit, &heuristic, &spread);
            let line = match submit_as(&url, token.clone(), spec, job.id.clone(), cancel.clone()) {
                Ok(r) => ResultLine::from_report(&job, inst, time_limit, &r.json),
                Err(ClusterError::Input(e)) => {
                    ResultLine::from_error(&job, inst, time_limit, "input", e)
                }
                Err(ClusterError::Resource(e)) => {
                    ResultLine::from_error(&job, inst, time_limit, "resource", e)
                }
                // Cancelled before it started (Ctrl-C): not a result, the next run does it.
                Err(ClusterError::Cancelled(e)) => ResultLine {
                    status: "cancelled".into(),
                    ..ResultLine::from_error(&job, inst, time_limit, "cancelled", e)
                },
                Err(ClusterError::Internal(e)) => {
                    ResultLine::from_error(&job, inst, time_limit, "internal", e)
                }
            };
            let _ = tx.send(Event::Finished(Box::new(line)));
        }));
    }
    drop(tx);
    let mut resource_errors = 0usize;
    for event in rx {
        match event {
            Event::Started => progress.started_job(),
            Event::Finished(line) => {
                // A job cancelled by Ctrl-C is not a result: the next run does it.
                if cancel.load(Ordering::Relaxed) && line.status == "cancelled" {
                    continue;
                }
                writer.append(&line).map_err(SweepError::Run)?;
                progress.finished(&line);
                if line.error_class.as_deref() == Some("resource") {
                    resource_errors += 1;
                    if let Some(why) = local.as_mut().and_then(LocalCluster::exited) {
                        progress.note(&format!("sweep: the local cluster broke: {why}; stopping"));
                        cancel.store(true, Ordering::SeqCst);
                    }
                }
            }
        }
    }
    for t in threads {
        let _ = t.join();
    }
    progress.finish();
    if let Some(mut c) = local {
        c.stop();
    }
    let (solved, not_solved) = progress.counts();
    summary.ran = solved + not_solved;
    summary.solved = solved;
    summary.not_solved = not_solved;
    summary.interrupted = cancel.load(Ordering::Relaxed);
    summary.wall_seconds = started.elapsed().as_secs_f64();
    say(format!(
        "sweep: {} jobs ran ({} solved, {} not solved{}) in {:.1}s; {skipped} skipped; results in {}{}",
        summary.ran,
        solved,
        not_solved,
        if resource_errors > 0 { format!(", {resource_errors} could not run") } else { String::new() },
        summary.wall_seconds,
        results_path.display(),
        if summary.interrupted { " (interrupted: run the same command again to go on)" } else { "" }
    ));
    Ok(summary)
}

/// Orders jobs by decreasing problem size (its PDDL text, a free proxy for the work), stably:
/// workers pull jobs as they free up, so the long jobs start first and the short ones fill
/// the gaps, instead of one long job forming the sweep's tail on one worker while the others
/// idle (longest processing time first).
fn largest_first(jobs: &mut [Job], instances: &[Instance]) {
    jobs.sort_by_key(|j| std::cmp::Reverse(instances[j.instance].problem_pddl.len()));
}

enum Event {
    Started,
    Finished(Box<ResultLine>),
}

/// The cluster job of a sweep job.
fn job_spec(
    job: &Job,
    inst: &Instance,
    time_limit: f64,
    heuristic: &str,
    spread: &str,
) -> v1::JobSpec {
    v1::JobSpec {
        domain_name: inst.domain.display().to_string(),
        domain_pddl: inst.domain_pddl.clone(),
        problem_name: inst.problem.display().to_string(),
        problem_pddl: inst.problem_pddl.clone(),
        planner: job.planner.clone(),
        config_toml: job.config_toml.clone(),
        heuristic: heuristic.to_string(),
        time_limit_s: Some(time_limit),
        node_limit: None,
        spread: spread.to_string(),
        no_mutex_pruning: false,
        memory_limit_mib: None,
    }
}

/// Finds Fast Downward here and hands it to the workers this process starts (they inherit
/// `$FAST_DOWNWARD`); remote workers find their own.
fn prepare_fast_downward(o: &Options, say: &dyn Fn(String)) -> Result<(), SweepError> {
    match plahx_worker::fast_downward::locate(o.fast_downward.as_deref()) {
        Ok(fd) => {
            say(format!(
                "sweep: Fast Downward {} ({})",
                fd.driver.display(),
                fd.found_by
            ));
            // Set before any thread of ours starts (the cluster's children copy it).
            std::env::set_var("FAST_DOWNWARD", &fd.driver);
            if let Some(py) = &fd.python {
                std::env::set_var("PYTHON", py);
            }
            Ok(())
        }
        Err(e) if o.target.cluster.is_some() => {
            say(format!(
                "sweep: warning: {e} here; the cluster's workers must find it themselves"
            ));
            Ok(())
        }
        Err(e) => Err(SweepError::Input(e.to_string())),
    }
}

fn worker_count(url: &str, token: Option<plahx_proto::grpc::Token>) -> Result<usize, String> {
    super::daemon::runtime().block_on(async {
        let mut c = super::client::jobs_client(url, token).await?;
        let r = c
            .status(v1::StatusRequest {})
            .await
            .map_err(|s| format!("the coordinator at {url} did not answer: {}", s.message()))?;
        Ok(r.into_inner().workers.len())
    })
}
