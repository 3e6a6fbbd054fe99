//! `plahx solve`: a task in words → Z → validated plan, in one process, or with `--cluster URL`
//! on a coordinator, which translates the text with its own model and plans each checked Z
//! on its workers (`plahx_coordinator::solve`); the plan it returns is validated here again.
//!
//! In one process the planning stage is `plahx_translate::solve::LocalPlanner`; on the cluster
//! the same translation loop runs on the coordinator, so both print the same report.

use super::llm::LlmFlags;
use super::plan::PlahxFlags;
use super::translate::TaskArgs;
use super::{interrupt_flag, Exit, EXIT_CODES_HELP};
use clap::Args;
use plahx_core::plahx::RunLimits;
use plahx_core::plan::format_plan;
use plahx_core::planner::Status;
use plahx_translate::solve::{solve_text, LocalPlanner, SolveReport};
use plahx_translate::{OutcomeClass, TargetDomain, TranslateConfig, TranslateError, Translator};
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
    /// Print one JSON object: plan, status, z, tokens, times, error_class, warnings, translation.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub llm: LlmFlags,
    #[command(flatten)]
    pub plahx: PlahxFlags,
    /// Hand the text to the coordinator at URL: it translates with its own model (`plahx
    /// coordinator --llm …`; here only the per-request settings apply: --shots,
    /// --temperature, --max-tokens, --no-grammar, --repair, --fewer-facts) and plans on its
    /// workers; the plan is validated here again, and `--json` adds a `cluster` object.
    #[arg(long, value_name = "URL", help_heading = "Cluster")]
    pub cluster: Option<String>,
    /// File whose first line is the cluster's token (with --cluster).
    #[arg(
        long,
        value_name = "FILE",
        requires = "cluster",
        help_heading = "Cluster"
    )]
    pub token_file: Option<PathBuf>,
    /// With --cluster: spread the islands over the free workers (always), run each plan job
    /// whole on one worker (never), or let the coordinator decide (auto).
    #[arg(long, default_value = "always", value_parser = ["auto", "always", "never"], help_heading = "Cluster")]
    pub spread: String,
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
    if let Some(url) = &a.cluster {
        return on_cluster(&a, url, &domain, text, plahx);
    }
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

/// `solve --cluster URL`: the coordinator translates and plans; the plan is checked here on
/// the Z it came from before it is printed.
fn on_cluster(
    a: &SolveArgs,
    url: &str,
    domain: &TargetDomain,
    text: String,
    plahx: plahx_core::plahx::PlahxConfig,
) -> Exit {
    let token = match super::daemon::token(&a.token_file) {
        Ok(t) => t,
        Err(e) => return e,
    };
    let (settings, defaults) = match request_settings(&a.llm, a.plahx.config.as_ref()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::InputError;
        }
    };
    let demos_json = match &a.task.examples {
        Some(dir) => {
            // The coordinator's k may differ: it takes the first k of these.
            match plahx_translate::demos::from_dir(dir, defaults.shots, &Default::default()) {
                Ok(d) => serde_json::to_string(&d).expect("demonstrations serialise"),
                Err(e) => return error_exit(&e),
            }
        }
        None => String::new(),
    };
    // A benchmark domain (by name, or a file with its very text) travels by name, any other
    // domain file as its text.
    let (domain_spec, domain_pddl) = match domain.builtin {
        Some(d) => (d.name().to_string(), String::new()),
        None => (a.task.domain.clone(), domain.pddl.clone()),
    };
    let spec = plahx_proto::v1::SolveSpec {
        domain: domain_spec,
        domain_pddl,
        text,
        translate_toml: settings,
        demos_json,
        plan: Some(plahx_proto::v1::JobSpec {
            planner: "plahx".into(),
            config_toml: toml::to_string(&plahx).expect("configs serialise"),
            heuristic: "ff".into(),
            time_limit_s: a.time_limit,
            spread: a.spread.clone(),
            ..Default::default()
        }),
    };
    let mut json = match super::client::solve(url, token, spec, interrupt_flag()) {
        Ok(json) => json,
        Err(e) => return e.report(),
    };
    let report: SolveReport = match serde_json::from_value(json.clone()) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("internal error: unreadable solve report from the coordinator: {e}");
            return Exit::Failure;
        }
    };
    if let Err(e) = revalidate(domain, &report) {
        eprintln!("internal error: {e}");
        json["status"] = serde_json::json!("internal_error");
        if a.json {
            println!("{json}");
        }
        return Exit::Failure;
    }
    emit_with(a, &report, Some(&json))
}

/// Checks a successful report's plan against its own Z, here, with this process's validator.
fn revalidate(domain: &TargetDomain, r: &SolveReport) -> Result<(), String> {
    if r.status != OutcomeClass::Success {
        return Ok(());
    }
    let z =
        r.z.as_deref()
            .ok_or("the coordinator reported a plan without its Z")?;
    let (task, _) = plahx_core::abstraction::check(
        &domain.model,
        &plahx_core::pddl::SourceFile::new("Z (from the coordinator)", z),
    )
    .map_err(|d| format!("the coordinator's Z does not check here: {d}"))?;
    let mut planner = r
        .planner
        .clone()
        .ok_or("the coordinator reported a plan without the planner's report")?;
    plahx_core::planner::accept_plan(&task, r.plan.clone(), &mut planner);
    if planner.status != Status::Solved {
        return Err(format!(
            "the coordinator's plan fails validation here: {}",
            planner.reason.unwrap_or_default()
        ));
    }
    Ok(())
}

/// The per-request translation settings of `solve --cluster` as TOML (the config file's
/// translation keys, then the flags; a model setting in either is refused by name), and the
/// config they make of the defaults.
pub fn request_settings(
    llm: &LlmFlags,
    config_file: Option<&PathBuf>,
) -> Result<(String, TranslateConfig), String> {
    if let Some(flag) = llm.model_flags_given().first() {
        return Err(format!(
            "{flag} chooses the model, which with --cluster is the coordinator's: give it to \
             `plahx coordinator` (or to `plahx cluster … -- solve`, which passes it on)"
        ));
    }
    let mut table = toml::Table::new();
    if let Some(path) = config_file {
        table = toml::from_str(&super::llm::translate_section(path)?)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        if let Some(key) = table
            .keys()
            .find(|k| !plahx_translate::config::REQUEST_KEYS.contains(&k.as_str()))
        {
            return Err(format!(
                "{}: `{key}` chooses the model, which with --cluster is the coordinator's",
                path.display()
            ));
        }
    }
    let mut set = |key: &str, v: toml::Value| {
        table.insert(key.to_string(), v);
    };
    if let Some(k) = llm.shots {
        set("shots", toml::Value::Integer(k as i64));
    }
    if let Some(t) = llm.temperature {
        set("temperature", toml::Value::Float(t as f64));
    }
    if let Some(m) = llm.max_tokens {
        set("max_tokens", toml::Value::Integer(m as i64));
    }
    if let Some(r) = llm.repair {
        set("repair", toml::Value::Integer(r as i64));
    }
    if llm.no_grammar {
        set("grammar", toml::Value::Boolean(false));
    }
    if llm.fewer_facts {
        set("complete_facts", toml::Value::Boolean(true));
    }
    let text = toml::to_string(&table).map_err(|e| e.to_string())?;
    let config = TranslateConfig::default().with_request(&text)?;
    Ok((text, config))
}

fn emit(a: &SolveArgs, r: &SolveReport) -> Exit {
    emit_with(a, r, None)
}

/// Prints a report; `json`, when given, is what `--json` prints (the cluster's report with its
/// `cluster` object).
fn emit_with(a: &SolveArgs, r: &SolveReport, json: Option<&serde_json::Value>) -> Exit {
    let exit = match (r.status, r.planner.as_ref().map(|p| p.status)) {
        (OutcomeClass::Success, _) => Exit::Success,
        (OutcomeClass::PlanInvalid, Some(Status::Unsolvable)) => Exit::Unsolvable,
        (OutcomeClass::PlanInvalid, Some(Status::Limit)) => Exit::TimeLimit,
        (OutcomeClass::PlanInvalid, Some(Status::Cancelled)) => Exit::Interrupted,
        (OutcomeClass::PlanInvalid, _) => Exit::NoPlanIncomplete,
        _ => Exit::TranslationFailed,
    };
    if a.json {
        match json {
            Some(j) => println!("{j}"),
            None => println!("{}", serde_json::to_string(r).expect("reports serialise")),
        }
        return exit;
    }
    if r.status == OutcomeClass::Success {
        print!("{}", format_plan(&r.plan));
        eprintln!(
            "solved: plan of length {} (validated against the translated task)",
            r.plan.len()
        );
        for w in &r.warnings {
            eprintln!("warning: {w}");
        }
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
