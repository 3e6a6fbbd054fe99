//! Solves: a task in words, translated here and planned on the workers (`plahx solve
//! --cluster`).
//!
//! The coordinator owns one [`Translator`], built from its `--llm …` flags on the first solve
//! (loading a model costs seconds, and a planning-only cluster never pays it) and shared by
//! every later one; a request may choose only the settings that leave the loaded model alone
//! (`plahx_translate::config::REQUEST_KEYS`). Each solve runs on a blocking thread through
//! `plahx_translate::solve::solve_text_with`, the same loop as the in-process `plahx solve`,
//! with [`ClusterPlanner`] as its plan stage: every checked Z is embedded in a problem and
//! submitted as an ordinary plan job (queue, islands on the workers, journal, validation), and
//! the solve waits for its outcome. Repair rounds therefore re-plan on the cluster, and a
//! solve asked again reuses the journaled plan of a Z planned before.
//!
//! A solve is not journaled itself: its completions are in the translator's cache and its
//! plan jobs in the journal, so running it again costs little.

use crate::journal::JobOutcome;
use crate::state::Shared;
use plahx_core::abstraction::Abstraction;
use plahx_core::pddl::{LiftedTask, SourceFile};
use plahx_core::planner::PlanReport;
use plahx_proto::v1;
use plahx_translate::demos::Demonstration;
use plahx_translate::solve::{solve_text_with, PlanStage};
use plahx_translate::{TargetDomain, TranslateError, Translator};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

/// The stage name of a solve's first event.
pub const TRANSLATING: &str = "translating";
/// The stage name of each checked Z handed to the planner.
pub const PLANNING: &str = "planning";

/// The solves of one coordinator and the translator they share.
#[derive(Default)]
pub struct Solves {
    translator: Mutex<Option<Arc<Translator>>>,
    running: Mutex<HashMap<String, Arc<SolveControl>>>,
    next: AtomicU64,
}

/// What `Cancel` reaches in a running solve.
#[derive(Default)]
pub struct SolveControl {
    /// The translator's Ctrl-C flag; also stops the solve before its next plan job.
    cancel: Arc<AtomicBool>,
    /// The plan job running now, if any.
    plan_job: Mutex<Option<String>>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Solves {
    /// A fresh solve id and its control.
    pub fn begin(&self) -> (String, Arc<SolveControl>) {
        let n = self.next.fetch_add(1, Ordering::Relaxed) + 1;
        let id = format!("solve-{:x}-{n}", std::process::id());
        let control = Arc::new(SolveControl::default());
        lock(&self.running).insert(id.clone(), control.clone());
        (id, control)
    }

    pub fn end(&self, id: &str) {
        lock(&self.running).remove(id);
    }

    /// Stops a running solve (its translation at the next token, its plan job now); false if
    /// there is no such solve.
    pub fn cancel(&self, shared: &Shared, id: &str) -> bool {
        let Some(control) = lock(&self.running).get(id).cloned() else {
            return false;
        };
        control.cancel.store(true, Ordering::SeqCst);
        if let Some(job) = lock(&control.plan_job).clone() {
            shared.cancel_job(&job);
        }
        true
    }

    /// The shared translator, built on first use.
    fn translator(&self, shared: &Shared) -> Result<Arc<Translator>, TranslateError> {
        // Held while a model loads, so that concurrent first solves load it once.
        let mut slot = lock(&self.translator);
        if let Some(t) = &*slot {
            return Ok(t.clone());
        }
        let config = shared.options.translate.clone();
        tracing::info!(llm = %config.llm, "loading the translator for the first solve");
        let t = Arc::new(Translator::new(config)?);
        *slot = Some(t.clone());
        Ok(t)
    }
}

/// A solve request, read and checked before anything runs.
pub struct SolveInput {
    domain: TargetDomain,
    text: String,
    settings: String,
    demos: Option<Vec<Demonstration>>,
    plan: v1::JobSpec,
}

/// Reads a request; `Err` names the field at fault (the client gets INVALID_ARGUMENT).
pub fn read_request(spec: v1::SolveSpec) -> Result<SolveInput, String> {
    let domain = if spec.domain_pddl.is_empty() {
        TargetDomain::benchmark(&spec.domain).ok_or_else(|| format!("domain `{}` is not one of blocks, hanoi, grippers, rearrangement: send the domain file's text in `domain_pddl`", spec.domain))?
    } else {
        let name = if spec.domain.is_empty() {
            "domain.pddl"
        } else {
            &spec.domain
        };
        TargetDomain::from_source(&SourceFile::new(name, &spec.domain_pddl))
            .map_err(|e| e.to_string())?
    };
    plahx_translate::translator::check_text(&spec.text).map_err(|e| e.to_string())?;
    // The settings are checked against the coordinator's config when the solve starts; their
    // keys can be checked now.
    plahx_translate::TranslateConfig::default()
        .with_request(&spec.translate_toml)
        .map_err(|e| format!("translate_toml: {e}"))?;
    let demos = if spec.demos_json.is_empty() {
        if domain.builtin.is_none() {
            return Err(format!(
                "domain `{}` is not a benchmark domain: send demonstrations (`--examples DIR`)",
                domain.name
            ));
        }
        None
    } else {
        Some(
            serde_json::from_str::<Vec<Demonstration>>(&spec.demos_json)
                .map_err(|e| format!("demos_json: {e}"))?,
        )
    };
    let plan = spec.plan.unwrap_or_default();
    if plan.planner != "plahx" {
        return Err(format!(
            "plan.planner `{}`: a solve plans with plahx",
            plan.planner
        ));
    }
    plahx_core::plahx::PlahxConfig::from_toml(&plan.config_toml)
        .map_err(|e| format!("plan.config_toml: {e}"))?;
    Ok(SolveInput {
        domain,
        text: spec.text,
        settings: spec.translate_toml,
        demos,
        plan,
    })
}

/// Runs a solve to its outcome: the report `plahx solve --json` prints (with the last plan
/// job's `cluster` object), or the error and its class. Blocks: call it off the runtime.
pub fn run(
    shared: &Shared,
    id: &str,
    input: SolveInput,
    control: &SolveControl,
    runtime: tokio::runtime::Handle,
) -> JobOutcome {
    stage(shared, id, TRANSLATING, 0, "", "");
    let translator = match shared
        .solves
        .translator(shared)
        .and_then(|t| t.for_request(&input.settings, control.cancel.clone()))
    {
        Ok(t) => t,
        Err(e) => return failed(&e, None),
    };
    let planner = ClusterPlanner {
        shared,
        solve: id,
        domain: &input.domain,
        template: input.plan.clone(),
        control,
        runtime,
        attempts: Mutex::new(Vec::new()),
    };
    let report = solve_text_with(
        &translator,
        &input.domain,
        &input.text,
        &planner,
        input.demos.as_deref(),
    );
    let attempts = planner
        .attempts
        .into_inner()
        .unwrap_or_else(|p| p.into_inner());
    let last = attempts.last();
    match report {
        Ok(r) => {
            let mut json = serde_json::to_value(&r).expect("reports serialise");
            json["plan_jobs"] = attempts.iter().map(|a| a.job.clone()).collect();
            if let Some(cluster) = last.and_then(|a| a.cluster.clone()) {
                json["cluster"] = cluster;
            }
            JobOutcome {
                report_json: json.to_string(),
                error: String::new(),
                error_class: String::new(),
            }
        }
        Err(_) if control.cancel.load(Ordering::SeqCst) => failed(&TranslateError::Cancelled, None),
        Err(e) => failed(&e, last.and_then(|a| a.error_class.clone())),
    }
}

/// A failed solve's outcome; `planner_class` is the class of the plan job that failed it.
fn failed(e: &TranslateError, planner_class: Option<String>) -> JobOutcome {
    let class = match (e, planner_class) {
        (TranslateError::Cancelled, _) => "cancelled".to_string(),
        (_, Some(class)) => class,
        (
            TranslateError::Backend { .. } | TranslateError::Cache(_) | TranslateError::Model(_),
            _,
        ) => "resource".into(),
        _ => "input".into(),
    };
    JobOutcome {
        report_json: String::new(),
        error: e.to_string(),
        error_class: class,
    }
}

/// Announces a stage of solve `id` (to its client and to watchers).
fn stage(shared: &Shared, id: &str, stage: &str, attempt: u32, plan_job: &str, z: &str) {
    let _ = shared.events.send(v1::JobEvent {
        job_id: id.to_string(),
        seconds: shared.started.elapsed().as_secs_f64(),
        kind: Some(v1::job_event::Kind::Solve(v1::SolveStage {
            stage: stage.into(),
            attempt,
            plan_job: plan_job.into(),
            z: z.into(),
        })),
    });
}

/// One checked Z planned on the cluster.
struct PlanAttempt {
    job: String,
    cluster: Option<serde_json::Value>,
    /// Set when the plan job failed rather than reported (input, resource, cancelled, …).
    error_class: Option<String>,
}

/// The plan stage of a solve on the coordinator: each checked Z becomes a plan job.
struct ClusterPlanner<'a> {
    shared: &'a Shared,
    solve: &'a str,
    domain: &'a TargetDomain,
    /// The request's planning fields; the domain and problem are filled in per Z.
    template: v1::JobSpec,
    control: &'a SolveControl,
    runtime: tokio::runtime::Handle,
    attempts: Mutex<Vec<PlanAttempt>>,
}

impl ClusterPlanner<'_> {
    fn spec(&self, task: &LiftedTask) -> (v1::JobSpec, Abstraction) {
        let z = Abstraction::from_task(task);
        let spec = v1::JobSpec {
            domain_name: format!("{}.pddl", self.domain.name),
            domain_pddl: self.domain.pddl.clone(),
            problem_name: "translated-task.pddl".into(),
            problem_pddl: z.to_problem(&self.domain.name, "translated-task"),
            ..self.template.clone()
        };
        (spec, z)
    }

    /// The plan job's outcome: the journaled one of a job finished before, else a new run.
    fn outcome(&self, job: &str, spec: v1::JobSpec) -> JobOutcome {
        if let Some(done) = self.shared.finished(job) {
            return done;
        }
        *lock(&self.control.plan_job) = Some(job.to_string());
        let mut rx = self.shared.submit(job, spec, true);
        // A cancel that came before the job existed.
        if self.control.cancel.load(Ordering::SeqCst) {
            self.shared.cancel_job(job);
        }
        let outcome = self.runtime.block_on(async {
            loop {
                if let Some(o) = rx.borrow_and_update().clone() {
                    return o;
                }
                if rx.changed().await.is_err() {
                    return crate::job::JobError::Internal("the plan job vanished".into())
                        .outcome();
                }
            }
        });
        *lock(&self.control.plan_job) = None;
        outcome
    }
}

impl PlanStage for ClusterPlanner<'_> {
    fn plan(&self, task: &LiftedTask) -> Result<PlanReport, String> {
        if self.control.cancel.load(Ordering::SeqCst) {
            return Err("cancelled".into());
        }
        let (spec, z) = self.spec(task);
        let job = crate::job::job_id(&spec);
        let attempt = lock(&self.attempts).len() as u32 + 1;
        stage(
            self.shared,
            self.solve,
            PLANNING,
            attempt,
            &job,
            &z.to_string(),
        );
        let outcome = self.outcome(&job, spec);
        let mut record = PlanAttempt {
            job,
            cluster: None,
            error_class: None,
        };
        let result = if outcome.error.is_empty() {
            serde_json::from_str::<serde_json::Value>(&outcome.report_json)
                .map_err(|e| format!("unreadable plan report: {e}"))
                .and_then(|json| {
                    record.cluster = json.get("cluster").cloned();
                    serde_json::from_value::<PlanReport>(json)
                        .map_err(|e| format!("unreadable plan report: {e}"))
                })
        } else {
            Err(outcome.error)
        };
        if result.is_err() {
            record.error_class = Some(match outcome.error_class.as_str() {
                "" => "internal".into(),
                class => class.into(),
            });
        }
        lock(&self.attempts).push(record);
        result
    }
}
