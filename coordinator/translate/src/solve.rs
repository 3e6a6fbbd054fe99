//! Text to validated plan in one process: translate, embed Z, ground, plan, validate.
//!
//! The planning stage sits behind [`PlanStage`]: [`LocalPlanner`] is the PLAHX population
//! search of `plahx-core` in this process (`planner::plahx_and_validate`); the coordinator's
//! `ClusterPlanner` (`plahx solve --cluster`) submits each checked Z as a plan job to its
//! workers. The plans of both have passed the lifted validator.
//! With repair rounds on, planner failures go back to the model like checker errors.

use crate::error::{Failure, OutcomeClass, TranslateError};
use crate::target::TargetDomain;
use crate::translator::{TranslateRequest, Translation, Translator};
use plahx_core::ground::ground;
use plahx_core::pddl::LiftedTask;
use plahx_core::plahx::{PlahxConfig, RunLimits};
use plahx_core::planner::{plahx_and_validate, PlanReport, Status};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Plans a checked task; every returned plan has passed the validator.
pub trait PlanStage {
    /// Plans `task`; `Err` is a planner input error (a bad configuration), not "no plan".
    fn plan(&self, task: &LiftedTask) -> Result<PlanReport, String>;
}

/// The PLAHX planner in this process.
#[derive(Clone, Debug, Default)]
pub struct LocalPlanner {
    /// Table 5's parameters.
    pub config: PlahxConfig,
    /// Time limit and Ctrl-C flag.
    pub limits: RunLimits,
}

impl PlanStage for LocalPlanner {
    fn plan(&self, task: &LiftedTask) -> Result<PlanReport, String> {
        let started = Instant::now();
        let ground_task = ground(task);
        // A message, not the typed error: it may go back to the model as repair feedback.
        plahx_and_validate(task, &ground_task, &self.config, &self.limits, started)
            .map_err(|e| e.to_string())
    }
}

/// Tokens of a solve, as `--json` prints them.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Tokens {
    /// t(𝒫) of the first round.
    pub prompt: usize,
    /// Completion tokens over all rounds.
    pub completion: usize,
    /// Prompt and completion tokens over all rounds.
    pub total: usize,
}

/// Seconds per stage.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Times {
    /// Translation (all rounds).
    pub translate_s: f64,
    /// Planning (every planner call, those of repair rounds included).
    pub plan_s: f64,
    /// Everything.
    pub total_s: f64,
}

/// The result of `plahx solve`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SolveReport {
    /// `success` or the failure's class.
    pub status: OutcomeClass,
    /// The failure's class (absent on success).
    pub error_class: Option<OutcomeClass>,
    /// The failure.
    pub error: Option<Failure>,
    /// The validated plan (action names, as `plahx plan --json` prints them).
    pub plan: Vec<String>,
    /// The checked Z text.
    pub z: Option<String>,
    /// Token counts.
    pub tokens: Tokens,
    /// Stage times.
    pub times: Times,
    /// Repair rounds used (0 = first shot).
    pub repair_rounds: usize,
    /// The translation in full.
    pub translation: Translation,
    /// The planner's report, when it ran.
    pub planner: Option<PlanReport>,
    /// Cautions about a result that stands, in words (see [`warnings`]).
    #[serde(default)]
    pub warnings: Vec<String>,
}

/// What a user should look at twice in a successful solve: an empty plan means the goal already
/// holds in Z's initial state, which a task that asks for a change gets only from a translation
/// that wrote goal facts into the initial state.
///
/// ```
/// use plahx_translate::solve::warnings;
/// use plahx_translate::OutcomeClass;
/// assert_eq!(warnings(OutcomeClass::Success, &[]).len(), 1);
/// assert!(warnings(OutcomeClass::Success, &["(pick-up b1)".to_string()]).is_empty());
/// assert!(warnings(OutcomeClass::SyntaxError, &[]).is_empty());
/// ```
pub fn warnings(status: OutcomeClass, plan: &[String]) -> Vec<String> {
    if status == OutcomeClass::Success && plan.is_empty() {
        vec![
            "the goal already holds in Z's initial state, so the plan is empty; if the task \
              asks for a change, the translation has put goal facts into the initial state"
                .to_string(),
        ]
    } else {
        Vec::new()
    }
}

/// Why a planner report is not a plan, in words for the model and the user.
pub fn plan_failure(r: &PlanReport) -> String {
    match r.status {
        Status::Solved => "solved".into(),
        Status::Unsolvable => format!(
            "the task is unsolvable ({})",
            r.reason.as_deref().unwrap_or("proved by exhaustive search")
        ),
        Status::Limit => "no plan within the planner's limits".into(),
        Status::NoPlan => "the planner found no plan".into(),
        Status::Cancelled => "interrupted".into(),
        Status::InternalError => format!(
            "planner internal error: {}",
            r.reason.as_deref().unwrap_or("")
        ),
    }
}

/// Translates `text` (with the train split's demonstrations) and plans the result.
pub fn solve_text(
    translator: &Translator,
    domain: &TargetDomain,
    text: &str,
    planner: &dyn PlanStage,
) -> Result<SolveReport, TranslateError> {
    solve_text_with(translator, domain, text, planner, None)
}

/// [`solve_text`] with given demonstrations (`None`: the train split).
pub fn solve_text_with(
    translator: &Translator,
    domain: &TargetDomain,
    text: &str,
    planner: &dyn PlanStage,
    demos: Option<&[crate::demos::Demonstration]>,
) -> Result<SolveReport, TranslateError> {
    let started = Instant::now();
    let mut last: Option<PlanReport> = None;
    let mut planner_error: Option<String> = None;
    let mut planning_s = 0.0;
    let mut verifier = |task: &LiftedTask| -> Result<(), String> {
        let t = Instant::now();
        let result = planner.plan(task);
        planning_s += t.elapsed().as_secs_f64();
        match result {
            Ok(r) if r.status == Status::Solved => {
                last = Some(r);
                Ok(())
            }
            Ok(r) => {
                let why = plan_failure(&r);
                last = Some(r);
                Err(why)
            }
            Err(e) => {
                planner_error = Some(e.clone());
                Err(e)
            }
        }
    };
    let translation = translator.translate_with(TranslateRequest {
        domain,
        text,
        demos,
        truth: None,
        grammar: None,
        fewer_facts: None,
        verifier: Some(&mut verifier),
    })?;
    if let Some(e) = planner_error {
        return Err(TranslateError::Config(format!("planner: {e}")));
    }
    let plan_s = planning_s;
    let translate_s = started.elapsed().as_secs_f64() - plan_s;
    let status = match &translation.failure {
        Some(f) => f.class,
        None => OutcomeClass::Success,
    };
    let plan = match (&translation.failure, &last) {
        (None, Some(r)) => r.plan.clone(),
        _ => Vec::new(),
    };
    Ok(SolveReport {
        status,
        error_class: translation.failure.as_ref().map(|f| f.class),
        error: translation.failure.clone(),
        z: translation.z.as_ref().map(|z| z.to_string()),
        tokens: Tokens {
            prompt: translation.prompt_tokens(),
            completion: translation.completion_tokens(),
            total: translation.total_tokens(),
        },
        times: Times {
            translate_s,
            plan_s,
            total_s: started.elapsed().as_secs_f64(),
        },
        repair_rounds: translation.attempts.len().saturating_sub(1),
        warnings: warnings(status, &plan),
        plan,
        translation,
        planner: last,
    })
}
