//! One job from submission to result: read and ground the task (once), then either spread
//! its islands over the workers (the PLAHX driver runs here, the islands there) or hand the
//! whole job to one worker; validate the plan on the lifted task before it is reported.

use crate::archipelago::{ClusterArchipelago, ClusterStats};
use crate::journal::JobOutcome;
use crate::state::{JobInput, Shared};
use plahx_core::ground::GroundTask;
use plahx_core::pddl::{parse_task, LiftedTask, SourceFile};
use plahx_core::plahx::{
    island_sizes, ArchivedPlan, Driver, PlahxConfig, PlanSource, RunLimits, RunObserver,
};
use plahx_core::planner::{plahx_report, PlanReport, Status};
use plahx_core::validate::{validate_names, Verdict};
use plahx_proto::v1::{self, coordinator_message::Body};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Why a job produced no report.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    #[error("{0}")]
    Input(String),
    #[error("{0}")]
    Resource(String),
    #[error("{0}")]
    Internal(String),
}

impl JobError {
    fn class(&self) -> &'static str {
        match self {
            JobError::Input(_) => "input",
            JobError::Resource(_) => "resource",
            JobError::Internal(_) => "internal",
        }
    }

    pub fn outcome(&self) -> JobOutcome {
        JobOutcome {
            report_json: String::new(),
            error: self.to_string(),
            error_class: self.class().into(),
        }
    }
}

impl From<plahx_core::plahx::PlahxError> for JobError {
    fn from(e: plahx_core::plahx::PlahxError) -> Self {
        use plahx_core::plahx::ErrorClass;
        match e.class() {
            ErrorClass::Input => JobError::Input(e.to_string()),
            ErrorClass::Resource => JobError::Resource(e.to_string()),
            ErrorClass::Internal => JobError::Internal(e.to_string()),
        }
    }
}

/// A stable id for a job spec: the same spec gets the same id in every run.
pub fn job_id(spec: &v1::JobSpec) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |s: &str| {
        for b in s.bytes().chain([0xff]) {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    eat(&spec.domain_pddl);
    eat(&spec.problem_pddl);
    eat(&spec.planner);
    eat(&spec.config_toml);
    eat(&spec.heuristic);
    eat(&format!(
        "{:?}/{:?}/{}",
        spec.time_limit_s, spec.node_limit, spec.spread
    ));
    // Later fields count only when set, so that the ids of earlier specs stay what they were.
    if spec.no_mutex_pruning {
        eat("no-mutex-pruning");
    }
    if let Some(m) = spec.memory_limit_mib {
        eat(&format!("memory-limit {m}"));
    }
    format!("j{h:016x}")
}

/// A job's task, read and grounded.
struct Prepared {
    lifted: LiftedTask,
    task: GroundTask,
}

/// The job's task as read (every job: its input is checked here and its plan validated on
/// it); grounding waits until a job spreads, since a whole job is grounded on its worker.
fn read_task(spec: &v1::JobSpec) -> Result<LiftedTask, JobError> {
    let d = SourceFile::new(spec.domain_name.clone(), spec.domain_pddl.clone());
    let p = SourceFile::new(spec.problem_name.clone(), spec.problem_pddl.clone());
    let (lifted, _warnings) = parse_task(&d, &p).map_err(|e| JobError::Input(e.to_string()))?;
    Ok(lifted)
}

fn ground_task(spec: &v1::JobSpec, lifted: &LiftedTask) -> GroundTask {
    plahx_core::ground::ground_with(
        lifted,
        &plahx_core::ground::GroundOptions {
            mutex_pruning: !spec.no_mutex_pruning,
            ..Default::default()
        },
    )
}

fn plahx_config(spec: &v1::JobSpec) -> Result<PlahxConfig, JobError> {
    PlahxConfig::from_toml(&spec.config_toml).map_err(|e| JobError::Input(format!("config: {e}")))
}

/// Publishes generations and plans as events and journal lines.
struct Observer {
    shared: Arc<Shared>,
    job: String,
}

impl RunObserver for Observer {
    fn generation(&mut self, generation: u32, bound: u32, archive: usize) {
        self.shared.emit(
            &self.job,
            v1::job_event::Kind::Generation(v1::GenerationDone {
                generation,
                f_global: bound,
                archive: archive as u32,
                barrier_wait_s: 0.0,
            }),
        );
    }

    fn plan_archived(&mut self, plan: &ArchivedPlan) {
        let (island, generation) = match &plan.source {
            PlanSource::Population {
                island, generation, ..
            } => (*island, *generation),
            _ => (u32::MAX, 0),
        };
        self.shared.emit(
            &self.job,
            v1::job_event::Kind::Plan(v1::PlanArchived {
                cost: plan.cost,
                island,
                generation,
            }),
        );
        if let Some(mut j) = self.shared.journal() {
            j.plan(
                &self.job,
                serde_json::json!({ "cost": plan.cost, "source": plan.source, "plan": plan.plan }),
            );
        }
    }
}

/// Runs a job to its outcome (blocking: call from a blocking thread).
/// Whether a job's islands go to several workers. `always` and `never` are the user's;
/// `auto` (the default for sweeps) spreads only a job whose generations are long enough for
/// the barrier's round trip not to matter, and only when no other job is waiting for the
/// workers it would take (whole jobs on separate workers make a sweep faster than one job
/// on all of them). DESIGN.md explains the rule.
/// Grounds only when the cheap conditions leave the choice open; the ground task comes back
/// for the spreading job to use.
fn spreads(
    shared: &Shared,
    spec: &v1::JobSpec,
    lifted: &LiftedTask,
) -> Result<Option<GroundTask>, JobError> {
    if spec.planner != "plahx" {
        return Ok(None);
    }
    match spec.spread.as_str() {
        "always" => return Ok(Some(ground_task(spec, lifted))),
        "never" => return Ok(None),
        _ => {}
    }
    let config = plahx_config(spec)?;
    // One island spreads too when workers lend searches: the others borrow them.
    let divisible = config.islands >= 2 || shared.options.steal;
    if !divisible || shared.has_queued() || shared.registry().free().is_empty() {
        return Ok(None);
    }
    let task = ground_task(spec, lifted);
    Ok((generation_seconds(&task, &config) >= SPREAD_ABOVE_SECONDS).then_some(task))
}

/// A generation shorter than this runs whole on one worker under `auto`.
pub const SPREAD_ABOVE_SECONDS: f64 = 0.05;

/// A rough cost of one generation: N_pop local searches of up to 2000 expansions, each
/// expansion about four evaluations of hFF, timed on s_I over all actions (an overestimate:
/// subspaces are smaller).
pub fn generation_seconds(task: &GroundTask, config: &PlahxConfig) -> f64 {
    use plahx_core::heuristic::{FfHeuristic, Heuristic};
    use plahx_core::search::SearchTask;
    let view = SearchTask::new(task);
    let mut h = FfHeuristic::new(&view);
    let s = view.initial_state();
    let probes = 16;
    let t = Instant::now();
    for _ in 0..probes {
        std::hint::black_box(h.evaluate(&s));
    }
    let per_eval = t.elapsed().as_secs_f64() / probes as f64;
    per_eval * 4.0 * config.local_expansions.min(2000) as f64 * config.population as f64
}

/// Runs a job to its outcome on `first` (a worker the scheduler claimed for it) and, if it
/// spreads, every other free worker (blocking: call from a blocking thread).
pub fn run(
    shared: Arc<Shared>,
    job: String,
    spec: v1::JobSpec,
    inbox: Receiver<JobInput>,
    cancel: Arc<AtomicBool>,
    first: String,
) -> JobOutcome {
    let started = Instant::now();
    let result = (|| {
        let lifted = read_task(&spec)?;
        let ground = spreads(&shared, &spec, &lifted)?;
        // |A| and |F| are known here only for a spreading job (a whole job grounds on its
        // worker, whose report carries them): 0 otherwise.
        let size = |f: fn(&GroundTask) -> usize| ground.as_ref().map_or(0, |t| f(t) as u32);
        shared.emit(
            &job,
            v1::job_event::Kind::Accepted(v1::JobAccepted {
                ground_actions: size(|t| t.actions.len()),
                ground_facts: size(|t| t.facts.len()),
                islands: 0,
                workers: shared
                    .registry()
                    .live()
                    .into_iter()
                    .map(|w| w.name)
                    .collect(),
            }),
        );
        match ground {
            Some(task) => {
                let mut workers = vec![first];
                while let Some(w) = shared.claim_worker(&job, false) {
                    workers.push(w);
                }
                let prepared = Prepared { lifted, task };
                spread(
                    &shared, &job, &spec, &prepared, inbox, cancel, started, workers,
                )
            }
            None => whole(&shared, &job, &spec, &lifted, inbox, cancel, first),
        }
    })();
    match result {
        Ok(report_json) => JobOutcome {
            report_json,
            error: String::new(),
            error_class: String::new(),
        },
        Err(e) => e.outcome(),
    }
}

fn with_cluster(report: &PlanReport, stats: &ClusterStats) -> String {
    let mut v = serde_json::to_value(report).expect("reports serialise");
    v["cluster"] = serde_json::to_value(stats).expect("stats serialise");
    serde_json::to_string(&v).expect("reports serialise")
}

/// The islands on the workers, the driver here.
#[allow(clippy::too_many_arguments)]
fn spread(
    shared: &Arc<Shared>,
    job: &str,
    spec: &v1::JobSpec,
    p: &Prepared,
    inbox: Receiver<JobInput>,
    cancel: Arc<AtomicBool>,
    started: Instant,
    workers: Vec<String>,
) -> Result<String, JobError> {
    let config = plahx_config(spec)?;
    let task_bytes =
        postcard::to_allocvec(&p.task).map_err(|e| JobError::Internal(e.to_string()))?;
    let sizes = island_sizes(config.population, config.islands);
    let mut islands = ClusterArchipelago::new(
        shared.clone(),
        job.to_string(),
        inbox,
        cancel.clone(),
        task_bytes,
        spec.config_toml.clone(),
        sizes,
        workers,
    )?;
    let limits = RunLimits {
        time: spec.time_limit_s.map(Duration::from_secs_f64),
        cancel: Some(cancel),
    };
    let observer = Observer {
        shared: shared.clone(),
        job: job.to_string(),
    };
    let run = Driver::new(&p.task, &config, &limits)
        .observed(Box::new(observer))
        .run(&mut islands)?;
    let report = plahx_report(&p.lifted, &p.task, run, started);
    Ok(with_cluster(&report, &islands.stats))
}

/// The whole job on one worker; its plan is checked here. A lost worker's job starts again
/// on another (a whole job has no state worth keeping).
fn whole(
    shared: &Arc<Shared>,
    job: &str,
    spec: &v1::JobSpec,
    lifted: &LiftedTask,
    inbox: Receiver<JobInput>,
    cancel: Arc<AtomicBool>,
    first: String,
) -> Result<String, JobError> {
    let mut worker = first;
    loop {
        let Some(entry) = shared.registry().get(&worker).cloned() else {
            worker = wait_for_worker(shared, job, &inbox, &cancel)?;
            continue;
        };
        let outbox = entry.outbox.clone().expect("claimed workers are attached");
        outbox.control(Body::RunJob(v1::RunJob {
            job_id: job.to_string(),
            spec: Some(spec.clone()),
        }));
        let mut stats = ClusterStats {
            workers: 1,
            messages_sent: 1,
            ..Default::default()
        };
        stats.transport.insert(entry.name.clone(), "grpc".into());
        let mut cancel_sent = false;
        loop {
            if cancel.load(Ordering::Relaxed) && !cancel_sent {
                cancel_sent = true;
                outbox.control(Body::EndJob(v1::EndJob {
                    job_id: job.to_string(),
                }));
            }
            match inbox.recv_timeout(Duration::from_millis(100)) {
                Ok(JobInput::JobDone { worker: w, done }) if w == worker => {
                    outbox.control(Body::EndJob(v1::EndJob {
                        job_id: job.to_string(),
                    }));
                    stats.messages_received += 1;
                    stats.worker_busy_seconds = done.cpu_seconds;
                    return checked_report(lifted, &done.report_json, &stats);
                }
                Ok(JobInput::JobFailed { worker: w, failed }) if w == worker => {
                    return Err(JobError::Internal(format!(
                        "worker {}: {}",
                        entry.name, failed.reason
                    )));
                }
                Ok(JobInput::WorkerLost { worker: w, .. }) if w == worker => {
                    tracing::warn!(job, worker = %entry.name, "worker lost during a whole job; it starts again elsewhere");
                    worker = wait_for_worker(shared, job, &inbox, &cancel)?;
                    break;
                }
                Ok(_) | Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(JobError::Resource(
                        "the coordinator is shutting down".into(),
                    ))
                }
            }
        }
    }
}

/// A worker for a job whose worker was lost: a free one, else a busy one, else the next to
/// join (up to the coordinator's `worker_wait`).
fn wait_for_worker(
    shared: &Shared,
    job: &str,
    inbox: &Receiver<JobInput>,
    cancel: &AtomicBool,
) -> Result<String, JobError> {
    let deadline = Instant::now() + shared.options.worker_wait;
    loop {
        if let Some(w) = shared.claim_worker(job, true) {
            return Ok(w);
        }
        if Instant::now() >= deadline || cancel.load(Ordering::Relaxed) {
            return Err(JobError::Resource(
                "every worker was lost and none joined".into(),
            ));
        }
        let _ = inbox.recv_timeout(Duration::from_millis(50));
    }
}

/// A worker's report, its plan re-validated on the coordinator's own reading of the task.
fn checked_report(
    lifted: &LiftedTask,
    json: &str,
    stats: &ClusterStats,
) -> Result<String, JobError> {
    let mut report: PlanReport = serde_json::from_str(json)
        .map_err(|e| JobError::Internal(format!("unreadable report from a worker: {e}")))?;
    if report.status == Status::Solved {
        match validate_names(lifted, &report.plan) {
            Ok(Verdict::Valid { .. }) => {}
            other => {
                report.status = Status::InternalError;
                report.reason = Some(format!(
                    "a worker returned a plan the validator rejects: {other:?}"
                ));
                report.plan.clear();
            }
        }
    }
    Ok(with_cluster(&report, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> v1::JobSpec {
        v1::JobSpec {
            domain_pddl: "(define (domain d))".into(),
            problem_pddl: "(define (problem p) (:domain d))".into(),
            planner: "astar".into(),
            heuristic: "ff".into(),
            time_limit_s: Some(10.0),
            spread: "auto".into(),
            ..Default::default()
        }
    }

    #[test]
    fn the_same_spec_has_the_same_id_and_every_setting_changes_it() {
        assert_eq!(job_id(&spec()), job_id(&spec()));
        let mut no_mutex = spec();
        no_mutex.no_mutex_pruning = true;
        let mut memory = spec();
        memory.memory_limit_mib = Some(512);
        let mut names = spec();
        names.problem_name = "another name, the same text".into();
        let ids = [job_id(&spec()), job_id(&no_mutex), job_id(&memory)];
        assert_ne!(ids[0], ids[1]);
        assert_ne!(ids[0], ids[2]);
        assert_ne!(ids[1], ids[2]);
        assert_eq!(
            job_id(&names),
            ids[0],
            "names are labels, not part of the job"
        );
    }
}
