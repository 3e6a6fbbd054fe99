//! `plahx solve`: a task in words → Z → validated plan, in one process.
//!
//! The planning stage is `plahx_translate::solve::LocalPlanner`. A `--cluster URL` flag, when
//! the cluster exists, will build a cluster `PlanStage` instead; nothing else here changes.

use super::llm::LlmFlags;
use super::plan::PlahxFlags;
use super::translate::TaskArgs;
use super::{interrupt_flag, Exit, EXIT_CODES_HELP};
use clap::Args;
use plahx_core::plahx::RunLimits;
use plahx_core::plan::format_plan;
use plahx_core::planner::Status;
use plahx_translate::solve::{solve_text, LocalPlanner, SolveReport};
use plahx_translate::{OutcomeClass, TargetDomain, TranslateError, Translator};
use std::io::Read;
use std::path::PathBuf;
use std::time::Duration;

#[derive(Args, Debug)]
#[command(after_help = EXIT_CODES_HELP)]
pub struct SolveArgs {
    #[command(flatten)]
    pub task: TaskArgs,
    /// Planner time limit in seconds.
    #[arg(long, value_name = "S")]
    pub time_limit: Option<f64>,
    /// Print one JSON object: plan, status, z, tokens, times, error_class, translation.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub llm: LlmFlags,
    #[command(flatten)]
    pub plahx: PlahxFlags,
}

/// The task text from the argument, `-` (stdin) or `--task-file`.
pub fn task_text(text: &Option<String>, file: &Option<PathBuf>) -> Result<String, String> {
    match (text.as_deref(), file) {
        (_, Some(f)) => {
            std::fs::read_to_string(f).map_err(|e| format!("cannot read {}: {e}", f.display()))
        }
        (Some("-"), None) => {
            let mut s = String::new();
            std::io::stdin()
                .read_to_string(&mut s)
                .map_err(|e| format!("cannot read standard input: {e}"))?;
            Ok(s)
        }
        (Some(t), None) => Ok(t.to_string()),
        (None, None) => Err("give the task text, `-` or --task-file FILE".into()),
    }
}

/// The exit code of a translation error.
pub fn error_exit(e: &TranslateError) -> Exit {
    eprintln!("error: {e}");
    match e {
        TranslateError::Cancelled => Exit::Interrupted,
        TranslateError::Backend { .. } | TranslateError::Cache(_) => Exit::Failure,
        _ => Exit::InputError,
    }
}

/// Builds the translator (with Ctrl-C) from flags.
pub fn translator(llm: &LlmFlags, config_file: Option<&PathBuf>) -> Result<Translator, Exit> {
    let config = llm.config(config_file).map_err(|e| {
        eprintln!("error: {e}");
        Exit::InputError
    })?;
    let mut t = Translator::new(config).map_err(|e| error_exit(&e))?;
    t.set_cancel(interrupt_flag());
    Ok(t)
}

pub fn run(a: SolveArgs) -> Exit {
    let text = match task_text(&a.task.text, &a.task.task_file) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::InputError;
        }
    };
    let domain = match TargetDomain::resolve(&a.task.domain) {
        Ok(d) => d,
        Err(e) => return error_exit(&e),
    };
    let plahx = match a.plahx.config() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::InputError;
        }
    };
    let translator = match translator(&a.llm, a.plahx.config.as_ref()) {
        Ok(t) => t,
        Err(e) => return e,
    };
    let planner = LocalPlanner {
        config: plahx,
        limits: RunLimits {
            time: a.time_limit.map(Duration::from_secs_f64),
            cancel: Some(interrupt_flag()),
        },
    };
    let report = match &a.task.examples {
        Some(dir) => {
            let shots = match plahx_translate::demos::from_dir(
                dir,
                translator.config().shots,
                &Default::default(),
            ) {
                Ok(s) => s,
                Err(e) => return error_exit(&e),
            };
            solve_with_shots(&translator, &domain, &text, &planner, &shots)
        }
        None => solve_text(&translator, &domain, &text, &planner),
    };
    match report {
        Ok(r) => emit(&a, &r),
        Err(e) => error_exit(&e),
    }
}

fn solve_with_shots(
    translator: &Translator,
    domain: &TargetDomain,
    text: &str,
    planner: &LocalPlanner,
    shots: &[plahx_translate::demos::Demonstration],
) -> Result<SolveReport, TranslateError> {
    plahx_translate::solve::solve_text_with(translator, domain, text, planner, Some(shots))
}

fn emit(a: &SolveArgs, r: &SolveReport) -> Exit {
    let exit = match (r.status, r.planner.as_ref().map(|p| p.status)) {
        (OutcomeClass::Success, _) => Exit::Success,
        (OutcomeClass::PlanInvalid, Some(Status::Unsolvable)) => Exit::Unsolvable,
        (OutcomeClass::PlanInvalid, Some(Status::Limit)) => Exit::TimeLimit,
        (OutcomeClass::PlanInvalid, Some(Status::Cancelled)) => Exit::Interrupted,
        (OutcomeClass::PlanInvalid, _) => Exit::NoPlanIncomplete,
        _ => Exit::TranslationFailed,
    };
    if a.json {
        println!("{}", serde_json::to_string(r).expect("reports serialise"));
        return exit;
    }
    if r.status == OutcomeClass::Success {
        print!("{}", format_plan(&r.plan));
        eprintln!(
            "solved: plan of length {} (validated against the translated task)",
            r.plan.len()
        );
    } else if let Some(e) = &r.error {
        eprintln!("{e}");
        if let Some(d) = &e.diagnostic {
            eprintln!("{d}");
        }
        eprintln!("model output:\n{}", r.translation.completion());
    }
    if let Some(z) = &r.z {
        eprintln!("Z:\n{}", z.trim_end());
    }
    eprintln!(
        "tokens: prompt {}, completion {}, total {}; repair rounds {}; translate {:.2}s, plan {:.2}s, total {:.2}s",
        r.tokens.prompt,
        r.tokens.completion,
        r.tokens.total,
        r.repair_rounds,
        r.times.translate_s,
        r.times.plan_s,
        r.times.total_s
    );
    exit
}
