//! `plahx bench translate`: the paper's Tables 1–2 and Fig. 2 for PLAHX and its LLM baselines
//! on generated benchmarks, with any backend.
//!
//! For each benchmark directory (one domain, `plahx bench generate` format) the first `--count`
//! instances are evaluated; the demonstrations come from the train split with every evaluated
//! Z excluded. Methods:
//! - `plahx`: Z from k (u_i, z_i) shots, planned by PLAHX, once with the grammar and once
//!   without (`--grammar on,off`); with `--repair R` the first round is the first-shot result
//!   and the last the repaired one;
//! - `llm-p-fd` / `llm-p-ff`: one LLM+P translation (the full problem file) planned by Fast
//!   Downward lama-first, and by FD's lazy GBFS with hFF and preferred operators;
//! - `isr-llm`: domain and problem with self-refinement, planned by FD lama-first, with the
//!   domain-drift check.
//!
//! Every plan is judged by our validator on the ground-truth problem. Output in `--out`:
//! `results.jsonl`, `table1_success.md`, `table2_tokens.md`, `fig2_outcomes.{md,svg,png}`,
//! `tokens_vs_k.{md,svg,png}`, `speed.md`, and `README.md` with the command line.
//! `--resume` goes on from the `results.jsonl` of a stopped run (see [`Journal`]).

use super::baselines::{fast_downward, FastDownward};
use crate::cli::llm::LlmFlags;
use crate::cli::report::plots::{self, Bar, Figure, Panel};
use crate::cli::report::stats::{Interval, Series};
use crate::cli::Exit;
use clap::Args;
use plahx_core::abstraction::{self, Abstraction};
use plahx_core::pddl::{LiftedTask, SourceFile};
use plahx_core::plahx::RunLimits;
use plahx_core::planner::Status;
use plahx_translate::baselines::{self, drift};
use plahx_translate::demos::{self, Demonstration};
use plahx_translate::judge::classify_plan;
use plahx_translate::prompt::abstraction_prompt;
use plahx_translate::solve::{LocalPlanner, PlanStage};
use plahx_translate::{
    Attempt, BackendKind, Failure, OutcomeClass, TargetDomain, TranslateRequest, Translator,
};
use plahx_worker::fast_downward::{run as run_fast_downward, Ending};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
pub struct TranslateBenchArgs {
    /// Benchmark directories (`plahx bench generate` output), one domain each.
    #[arg(long, num_args = 1.., required = true, value_name = "DIR")]
    bench: Vec<PathBuf>,
    /// Methods: plahx, llm-p-fd, llm-p-ff, isr-llm.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "plahx,llm-p-fd,llm-p-ff,isr-llm"
    )]
    methods: Vec<String>,
    /// Instances per domain (the first N of each index).
    #[arg(long, default_value_t = 50, value_name = "N")]
    count: usize,
    /// PLAHX with the grammar on, off, or both.
    #[arg(long, value_delimiter = ',', default_value = "on,off")]
    grammar: Vec<String>,
    /// PLAHX with fewer facts to write (invariant-determined facts left out of Z and
    /// completed by the checker) off, on, or both (`-fewer` in the method name).
    /// (Not `--fewer-facts`: that flag of the shared model flags sets the default.)
    #[arg(long, value_delimiter = ',', default_value = "off")]
    fewer_facts_runs: Vec<String>,
    /// Blocks tasks asked twice through a fresh completion cache: the first pass misses,
    /// the second hits (0 = skip).
    #[arg(long, default_value_t = 0, value_name = "N")]
    cache_check: usize,
    /// Instances per domain for the token count against k = 1…6 (prompts only, no model
    /// answers; 0 = skip).
    #[arg(long, default_value_t = 10, value_name = "N")]
    k_sweep: usize,
    /// Blocks tasks timed without the completion cache, with prefix reuse on and off
    /// (embedded; 0 = skip).
    #[arg(long, default_value_t = 10, value_name = "N")]
    speed: usize,
    /// PLAHX planner time limit per task in seconds.
    #[arg(long, default_value_t = 30.0, value_name = "S")]
    plan_time_limit: f64,
    /// Fast Downward time limit per task in seconds.
    #[arg(long, default_value_t = 60.0, value_name = "S")]
    fd_timeout: f64,
    /// Fast Downward's driver (fast-downward.py or an executable) [default: $FAST_DOWNWARD,
    /// else the up-fast-downward Python package].
    #[arg(long, value_name = "PATH")]
    fast_downward: Option<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Keep the finished tasks of an earlier run of the same command in `OUT/results.jsonl`
    /// and run only the rest. Unlike the completion cache, this needs nothing but the output
    /// directory, so a stopped sweep can go on elsewhere. The records are trusted to come
    /// from the same settings: a changed flag is not noticed.
    #[arg(long)]
    resume: bool,
    #[command(flatten)]
    llm: LlmFlags,
}

/// One evaluated instance.
struct Instance {
    id: String,
    text: String,
    z: Abstraction,
    z_text: String,
    problem: String,
    optimal_plan: Vec<String>,
    truth: LiftedTask,
}

/// One domain's benchmark.
struct Bench {
    domain: TargetDomain,
    dir: PathBuf,
    instances: Vec<Instance>,
}

/// One result line.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Record {
    domain: String,
    method: String,
    id: String,
    /// Class of the first round.
    first_shot: OutcomeClass,
    /// Class after repair / self-refinement (equal to first_shot without repair).
    class: OutcomeClass,
    rounds: usize,
    prompt_tokens: usize,
    total_tokens: usize,
    completion_tokens: usize,
    generation_seconds: f64,
    prompt_seconds: f64,
    reused_prompt_tokens: usize,
    cached: bool,
    seconds: f64,
    message: Option<String>,
    drift: Option<f64>,
    /// Facts the checker completed (fewer-facts mode), over every round.
    completed_facts: usize,
}

/// `results.jsonl` as the run goes: each record is written and flushed when it is made, so a
/// long sweep can be followed with `tail -f`, and an interrupted one keeps every finished task
/// (the completion cache then lets a rerun replay them instead of asking the model again).
struct Journal {
    file: std::fs::File,
    path: PathBuf,
    records: Vec<Record>,
    cancel: Arc<AtomicBool>,
}

/// What a method run returns once Ctrl-C was seen: the tables are then written from the
/// records so far.
const INTERRUPTED: &str = "interrupted";

impl Journal {
    /// A new journal at `path`; with `resume`, it starts from the records already there.
    fn open(path: PathBuf, resume: bool, cancel: Arc<AtomicBool>) -> Result<Journal, String> {
        let kept = if resume && path.exists() {
            read_records(&path)?
        } else {
            Vec::new()
        };
        // Rewritten rather than appended to: a line cut short by a kill is dropped, not
        // continued.
        let file = std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut journal = Journal {
            file,
            path,
            records: Vec::new(),
            cancel,
        };
        for r in kept {
            journal.write(r)?;
        }
        Ok(journal)
    }

    /// Keeps `r`, unless Ctrl-C came while it was made: a Fast Downward run killed by the
    /// same signal would have made it look like a failure of the method.
    fn push(&mut self, r: Record) -> Result<(), String> {
        if self.cancel.load(Ordering::SeqCst) {
            return Err(INTERRUPTED.into());
        }
        self.write(r)
    }

    fn write(&mut self, r: Record) -> Result<(), String> {
        let line = serde_json::to_string(&r).expect("records serialise");
        writeln!(self.file, "{line}").map_err(|e| format!("{}: {e}", self.path.display()))?;
        self.records.push(r);
        Ok(())
    }

    /// Whether `method` has a record for `inst` of `domain` (from this run or a resumed one).
    /// A scan: one per task, beside a model call that takes seconds.
    fn has(&self, domain: &TargetDomain, method: &str, inst: &Instance) -> bool {
        self.records
            .iter()
            .any(|r| r.id == inst.id && r.method == method && r.domain == domain.name)
    }
}

/// The records of an earlier `results.jsonl`. Only its last line may be broken (a run killed
/// while writing it), and that line is dropped with a warning; a broken line anywhere else
/// means the file is not a journal of this command.
fn read_records(path: &Path) -> Result<Vec<Record>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let lines: Vec<&str> = text.lines().collect();
    let mut records = Vec::with_capacity(lines.len());
    for (n, line) in lines.iter().enumerate() {
        match serde_json::from_str::<Record>(line) {
            Ok(r) => records.push(r),
            Err(e) if n + 1 == lines.len() && !text.ends_with('\n') => {
                eprintln!(
                    "warning: {}:{}: dropping the unfinished last record ({e})",
                    path.display(),
                    n + 1
                );
            }
            Err(e) => {
                return Err(format!(
                    "{}:{}:{}: not a bench translate record: {e}",
                    path.display(),
                    n + 1,
                    e.column()
                ))
            }
        }
    }
    Ok(records)
}

fn read_index(dir: &Path, count: usize) -> Result<Bench, String> {
    let index = dir.join("index.jsonl");
    let text = std::fs::read_to_string(&index)
        .map_err(|e| format!("cannot read {}: {e}", index.display()))?;
    let domain_file = dir.join("domain.pddl");
    let domain = TargetDomain::from_file(&domain_file).map_err(|e| e.to_string())?;
    let mut instances = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if instances.len() == count {
            break;
        }
        let v: Value = serde_json::from_str(line)
            .map_err(|e| format!("{}:{}: {e}", index.display(), n + 1))?;
        let get = |k: &str| -> Result<String, String> {
            let rel = v[k]
                .as_str()
                .ok_or_else(|| format!("{}:{}: no `{k}`", index.display(), n + 1))?;
            std::fs::read_to_string(dir.join(rel))
                .map_err(|e| format!("cannot read {}: {e}", dir.join(rel).display()))
        };
        let problem = get("problem")?;
        let src_d = SourceFile::new(domain_file.display().to_string(), domain.pddl.clone());
        let src_p = SourceFile::new(format!("{}/problem.pddl", v["id"]), problem.clone());
        let truth = plahx_core::pddl::parse_task(&src_d, &src_p)
            .map_err(|d| d.to_string())?
            .0;
        let z_text = get("abstraction")?;
        instances.push(Instance {
            id: v["id"].as_str().unwrap_or("?").to_string(),
            text: get("task_file")?.trim_end().to_string(),
            z: Abstraction::from_task(&truth),
            z_text,
            problem,
            optimal_plan: get("optimal_plan")?
                .lines()
                .map(str::trim)
                .filter(|l| l.starts_with('('))
                .map(str::to_string)
                .collect(),
            truth,
        });
    }
    Ok(Bench {
        domain,
        dir: dir.to_path_buf(),
        instances,
    })
}

/// Plans checked Z texts with PLAHX, remembering results (the first-shot and repaired rounds
/// often share a Z).
struct PlahxJudge {
    planner: LocalPlanner,
    memo: HashMap<String, Option<Vec<String>>>,
}

impl PlahxJudge {
    fn plan(&mut self, task: &LiftedTask) -> Option<Vec<String>> {
        let key = Abstraction::from_task(task).to_string();
        if let Some(p) = self.memo.get(&key) {
            return p.clone();
        }
        let plan = match self.planner.plan(task) {
            Ok(r) if r.status == Status::Solved => Some(r.plan),
            _ => None,
        };
        self.memo.insert(key, plan.clone());
        plan
    }

    /// The class of one PLAHX round.
    fn judge(&mut self, domain: &TargetDomain, a: &Attempt, inst: &Instance) -> OutcomeClass {
        if let Some(f) = &a.failure {
            if f.class != OutcomeClass::PlanInvalid {
                return f.class;
            }
        }
        let src = plahx_translate::extract::region(
            &a.completion,
            plahx_translate::extract::Form::Sections,
        );
        let Ok((task, _)) = abstraction::check(&domain.model, &src) else {
            return OutcomeClass::SyntaxError;
        };
        let plan = self.plan(&task);
        classify_plan(
            &Abstraction::from_task(&task),
            &inst.z,
            &inst.truth,
            plan.as_deref(),
        )
    }
}

fn sums(attempts: &[Attempt]) -> (usize, usize, usize, f64, f64, usize, bool) {
    let prompt = attempts.first().map_or(0, |a| a.prompt_tokens);
    let total = attempts
        .iter()
        .map(|a| a.prompt_tokens + a.completion_tokens)
        .sum();
    let completion = attempts.iter().map(|a| a.completion_tokens).sum();
    let gen: f64 = attempts.iter().map(|a| a.generation_seconds).sum();
    let pr: f64 = attempts.iter().map(|a| a.prompt_seconds).sum();
    let reused = attempts.iter().map(|a| a.reused_prompt_tokens).sum();
    let cached = attempts.iter().all(|a| a.cached);
    (prompt, total, completion, gen, pr, reused, cached)
}

#[allow(clippy::too_many_arguments)]
fn record(
    domain: &TargetDomain,
    method: &str,
    inst: &Instance,
    attempts: &[Attempt],
    first_shot: OutcomeClass,
    class: OutcomeClass,
    message: Option<String>,
    seconds: f64,
    drift: Option<f64>,
) -> Record {
    let (prompt, total, completion, gen, pr, reused, cached) = sums(attempts);
    Record {
        domain: domain.name.clone(),
        method: method.to_string(),
        id: inst.id.clone(),
        first_shot,
        class,
        rounds: attempts.len(),
        prompt_tokens: prompt,
        total_tokens: total,
        completion_tokens: completion,
        generation_seconds: gen,
        prompt_seconds: pr,
        reused_prompt_tokens: reused,
        cached,
        seconds,
        message,
        drift,
        completed_facts: attempts.iter().map(|a| a.completed_facts).sum(),
    }
}

fn run_plahx(
    t: &Translator,
    bench: &Bench,
    shots: &[Demonstration],
    (grammar, fewer): (bool, bool),
    judge: &mut PlahxJudge,
    oracle: bool,
    journal: &mut Journal,
) -> Result<(), String> {
    let method = &plahx_method(grammar, fewer);
    for (done, inst) in (1..).zip(&bench.instances) {
        if journal.has(&bench.domain, method, inst) {
            continue;
        }
        let started = Instant::now();
        let planner = judge.planner.clone();
        let mut verifier = |task: &LiftedTask| -> Result<(), String> {
            match planner.plan(task) {
                Ok(r) if r.status == Status::Solved => Ok(()),
                Ok(r) => Err(plahx_translate::solve::plan_failure(&r)),
                Err(e) => Err(e),
            }
        };
        let tr = t
            .translate_with(TranslateRequest {
                domain: &bench.domain,
                text: &inst.text,
                demos: Some(shots),
                truth: oracle.then_some(inst.z_text.as_str()),
                grammar: Some(grammar),
                fewer_facts: Some(fewer),
                verifier: (t.config().repair > 0).then_some(&mut verifier as _),
            })
            .map_err(|e| e.to_string())?;
        let first = judge.judge(&bench.domain, &tr.attempts[0], inst);
        let last = judge.judge(&bench.domain, tr.attempts.last().expect("one round"), inst);
        journal.push(record(
            &bench.domain,
            method,
            inst,
            &tr.attempts,
            first,
            last,
            tr.failure.as_ref().map(Failure::to_string),
            started.elapsed().as_secs_f64(),
            None,
        ))?;
        progress(
            method,
            &bench.domain.name,
            done,
            bench.instances.len(),
            last,
        );
    }
    Ok(())
}

/// `plahx`, `plahx-nogrammar`, `plahx-fewer`, `plahx-nogrammar-fewer`.
fn plahx_method(grammar: bool, fewer: bool) -> String {
    format!(
        "plahx{}{}",
        if grammar { "" } else { "-nogrammar" },
        if fewer { "-fewer" } else { "" }
    )
}

/// Parses an `on,off` list.
fn switch_values(flag: &str, values: &[String]) -> Result<Vec<bool>, String> {
    values
        .iter()
        .map(|v| match v.as_str() {
            "on" => Ok(true),
            "off" => Ok(false),
            _ => Err(format!("--{flag} takes on and/or off, not `{v}`")),
        })
        .collect()
}

fn progress(method: &str, domain: &str, done: usize, total: usize, class: OutcomeClass) {
    tracing::info!("{method} {domain} {done}/{total}: {class}");
    if done == total || done.is_multiple_of(10) {
        eprintln!("  {method:<16} {domain:<14} {done:>3}/{total}");
    }
}

/// Plans `problem` (text) under `domain` (text) with FD configuration `planner`
/// (`fd-lama-first`, `fd-lazy-greedy-ff-pref`): its plan, unchecked (the caller classifies it
/// against the ground truth), or `None`. Ctrl-C stops it.
fn fd_plan(
    fd: &FastDownward,
    planner: &str,
    domain: &str,
    problem: &str,
    timeout: f64,
) -> Result<Option<Vec<String>>, String> {
    let cancel = crate::cli::interrupt_flag();
    let run = run_fast_downward(fd, planner, domain, problem, Some(timeout), &cancel)?;
    tracing::debug!(
        "Fast Downward {planner}: {:?} in {:.2}s",
        run.ending,
        run.wall_seconds
    );
    Ok(match run.ending {
        Ending::Plan(plan) => Some(plan),
        _ => None,
    })
}

#[allow(clippy::too_many_arguments)]
fn run_llm_p(
    t: &Translator,
    bench: &Bench,
    shots: &[Demonstration],
    fd: &FastDownward,
    methods: &[String],
    timeout: f64,
    oracle: bool,
    journal: &mut Journal,
) -> Result<(), String> {
    for (done, inst) in (1..).zip(&bench.instances) {
        let todo: Vec<(&str, &str)> = [
            ("llm-p-fd", "fd-lama-first"),
            ("llm-p-ff", "fd-lazy-greedy-ff-pref"),
        ]
        .into_iter()
        .filter(|(m, _)| methods.iter().any(|x| x == m) && !journal.has(&bench.domain, m, inst))
        .collect();
        if todo.is_empty() {
            continue;
        }
        let started = Instant::now();
        let tr = baselines::translate_llm_p(
            t,
            &bench.domain,
            shots,
            &inst.text,
            oracle.then_some(inst.problem.as_str()),
        )
        .map_err(|e| e.to_string())?;
        let secs = started.elapsed().as_secs_f64();
        let mut class = OutcomeClass::SyntaxError;
        for (method, config) in todo {
            let started = Instant::now();
            class = match (&tr.failure, &tr.task) {
                (Some(f), _) => f.class,
                (None, Some(task)) => {
                    let text = tr.problem_text.clone().unwrap_or_default();
                    let plan = fd_plan(fd, config, &bench.domain.pddl, &text, timeout)?;
                    classify_plan(
                        &Abstraction::from_task(task),
                        &inst.z,
                        &inst.truth,
                        plan.as_deref(),
                    )
                }
                (None, None) => OutcomeClass::SyntaxError,
            };
            journal.push(record(
                &bench.domain,
                method,
                inst,
                &tr.attempts,
                class,
                class,
                tr.failure.as_ref().map(Failure::to_string),
                secs + started.elapsed().as_secs_f64(),
                None,
            ))?;
        }
        progress(
            "llm-p",
            &bench.domain.name,
            done,
            bench.instances.len(),
            class,
        );
    }
    Ok(())
}

fn run_isr(
    t: &Translator,
    bench: &Bench,
    shots: &[Demonstration],
    fd: &FastDownward,
    timeout: f64,
    oracle: bool,
    journal: &mut Journal,
) -> Result<(), String> {
    let theta: Vec<(String, Vec<String>)> = bench
        .instances
        .iter()
        .take(20)
        .map(|i| (i.problem.clone(), i.optimal_plan.clone()))
        .collect();
    for (done, inst) in (1..).zip(&bench.instances) {
        if journal.has(&bench.domain, "isr-llm", inst) {
            continue;
        }
        let started = Instant::now();
        let mut plan: Option<Vec<String>> = None;
        let mut fd_error = None;
        let mut verifier = |domain_text: &str, task: &LiftedTask| -> Result<(), String> {
            let problem =
                Abstraction::from_task(task).to_problem(&task.domain.name, &task.problem_name);
            match fd_plan(fd, "fd-lama-first", domain_text, &problem, timeout) {
                Ok(Some(p)) => {
                    plan = Some(p);
                    Ok(())
                }
                Ok(None) => Err("Fast Downward found no plan for this domain and problem".into()),
                Err(e) => {
                    fd_error = Some(e.clone());
                    Err(e)
                }
            }
        };
        let truth = format!("{}\n{}", bench.domain.pddl_without_comments(), inst.problem);
        let tr = baselines::translate_isr(
            t,
            &bench.domain,
            shots,
            &inst.text,
            oracle.then_some(truth.as_str()),
            &mut verifier,
        )
        .map_err(|e| e.to_string())?;
        if let Some(e) = fd_error {
            return Err(format!("Fast Downward: {e}"));
        }
        let mut d = None;
        let judge = |a: &Attempt| -> OutcomeClass {
            a.failure
                .as_ref()
                .map_or(OutcomeClass::Success, |f| f.class)
        };
        let first = match judge(&tr.attempts[0]) {
            OutcomeClass::Success | OutcomeClass::PlanInvalid => OutcomeClass::PlanInvalid,
            c => c,
        };
        let class = match (&tr.failure, &tr.domain_text, &tr.task) {
            (Some(f), _, _) if f.class != OutcomeClass::PlanInvalid => f.class,
            (_, Some(dtext), Some(task)) => {
                let dr = drift(&bench.domain, dtext, &theta);
                d = Some(dr.value);
                if dr.drifted {
                    OutcomeClass::DomainDrift
                } else {
                    classify_plan(
                        &Abstraction::from_task(task),
                        &inst.z,
                        &inst.truth,
                        plan.as_deref(),
                    )
                }
            }
            (Some(f), _, _) => f.class,
            _ => OutcomeClass::SyntaxError,
        };
        // The first round's class is final only when it was not refined.
        let first = if tr.attempts.len() == 1 { class } else { first };
        journal.push(record(
            &bench.domain,
            "isr-llm",
            inst,
            &tr.attempts,
            first,
            class,
            tr.failure.as_ref().map(Failure::to_string),
            started.elapsed().as_secs_f64(),
            d,
        ))?;
        progress(
            "isr-llm",
            &bench.domain.name,
            done,
            bench.instances.len(),
            class,
        );
    }
    Ok(())
}

fn pct(n: usize, d: usize) -> String {
    if d == 0 {
        "–".into()
    } else {
        format!("{:.1}", 100.0 * n as f64 / d as f64)
    }
}

/// The methods of the records: the paper's order first, then any variant (`plahx-fewer`,
/// `plahx-nogrammar-fewer`, …) in the order it first appears, so that no run is left out of
/// the tables.
fn methods_in(records: &[Record]) -> Vec<String> {
    let order = [
        "plahx",
        "plahx-nogrammar",
        "llm-p-fd",
        "llm-p-ff",
        "isr-llm",
    ];
    let present: HashSet<&str> = records.iter().map(|r| r.method.as_str()).collect();
    let mut methods: Vec<String> = order
        .iter()
        .filter(|m| present.contains(*m))
        .map(|m| m.to_string())
        .collect();
    for r in records {
        if !methods.contains(&r.method) {
            methods.push(r.method.clone());
        }
    }
    methods
}

fn domains_in(records: &[Record]) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for r in records {
        if !v.contains(&r.domain) {
            v.push(r.domain.clone());
        }
    }
    v
}

fn table1(records: &[Record], repair: bool) -> String {
    let methods = methods_in(records);
    let mut s = String::from("# Table 1: success rate (%) on the test instances\n\n");
    s.push_str("Success: the plan passes our validator on the ground-truth problem.");
    if repair {
        s.push_str(" Each cell: first shot / after repair (PLAHX) or self-refinement (ISR-LLM).");
    }
    s.push_str("\n\n| domain | n |");
    for m in &methods {
        let _ = write!(s, " {m} |");
    }
    s.push_str("\n|---|---|");
    s.push_str(&"---|".repeat(methods.len()));
    s.push('\n');
    let mut rows = domains_in(records);
    rows.push("total".into());
    for d in &rows {
        let sel = |m: &str| -> Vec<&Record> {
            records
                .iter()
                .filter(|r| r.method == m && (d == "total" || &r.domain == d))
                .collect()
        };
        // An interrupted sweep has fewer tasks for its last method: such a cell says how many.
        let n = methods.iter().map(|m| sel(m).len()).max().unwrap_or(0);
        let _ = write!(s, "| {d} | {n} |");
        for m in &methods {
            let v = sel(m);
            let of = if v.len() == n {
                String::new()
            } else {
                format!(" (of {})", v.len())
            };
            let first = v
                .iter()
                .filter(|r| r.first_shot == OutcomeClass::Success)
                .count();
            let last = v
                .iter()
                .filter(|r| r.class == OutcomeClass::Success)
                .count();
            if repair && m != "llm-p-fd" && m != "llm-p-ff" {
                let _ = write!(s, " {} / {}{of} |", pct(first, v.len()), pct(last, v.len()));
            } else {
                let _ = write!(s, " {}{of} |", pct(last, v.len()));
            }
        }
        s.push('\n');
    }
    s
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (n, sum) = v.fold((0usize, 0.0), |(n, s), x| (n + 1, s + x));
    (n > 0).then(|| sum / n as f64)
}

fn table2(records: &[Record]) -> String {
    let methods = methods_in(records);
    let mut s = String::from(
        "# Table 2: mean token cost per task\n\nTokens: t(prompt) + t(completion) over every \
         round, by the backend's own tokenizer (first-round prompt tokens in parentheses).\n\n| domain |",
    );
    for m in &methods {
        let _ = write!(s, " {m} |");
    }
    s.push_str("\n|---|");
    s.push_str(&"---|".repeat(methods.len()));
    s.push('\n');
    for d in domains_in(records) {
        let _ = write!(s, "| {d} |");
        for m in &methods {
            let sel: Vec<&Record> = records
                .iter()
                .filter(|r| &r.method == m && r.domain == d)
                .collect();
            match (
                mean(sel.iter().map(|r| r.total_tokens as f64)),
                mean(sel.iter().map(|r| r.prompt_tokens as f64)),
            ) {
                (Some(t), Some(p)) => {
                    let _ = write!(s, " {t:.0} ({p:.0}) |");
                }
                _ => s.push_str(" – |"),
            }
        }
        s.push('\n');
    }
    s
}

fn fig2(records: &[Record]) -> (String, Vec<Bar>) {
    let methods = methods_in(records);
    let mut md =
        String::from("# Fig. 2: outcome classes (final class, % of tasks)\n\n| domain | method |");
    for c in OutcomeClass::ALL {
        let _ = write!(md, " {c} |");
    }
    md.push_str("\n|---|---|");
    md.push_str(&"---|".repeat(6));
    md.push('\n');
    let mut bars = Vec::new();
    for d in domains_in(records) {
        for m in &methods {
            let sel: Vec<&Record> = records
                .iter()
                .filter(|r| &r.method == m && r.domain == d)
                .collect();
            let counts: Vec<usize> = OutcomeClass::ALL
                .iter()
                .map(|c| sel.iter().filter(|r| r.class == *c).count())
                .collect();
            let _ = write!(md, "| {d} | {m} |");
            for &c in &counts {
                let _ = write!(md, " {} |", pct(c, sel.len()));
            }
            md.push('\n');
            bars.push(Bar {
                label: format!("{d} · {m}"),
                parts: counts
                    .iter()
                    .map(|&c| c as f64 / sel.len().max(1) as f64)
                    .collect(),
            });
        }
    }
    (md, bars)
}

/// Mean t(𝒫) against k for each method, counted with the backend's tokenizer.
fn k_sweep(
    t: &Translator,
    benches: &[Bench],
    n: usize,
) -> Result<(String, Option<Figure>), String> {
    let mut md = String::from(
        "# Token use against k\n\nMean t(prompt) in tokens of the first-round prompt, counted \
         with the backend's tokenizer (no model answers).\n\n| domain | method |",
    );
    for k in 1..=6 {
        let _ = write!(md, " k={k} |");
    }
    md.push_str("\n|---|---|");
    md.push_str(&"---|".repeat(6));
    md.push('\n');
    let mut panels = Vec::new();
    for b in benches {
        let exclude: HashSet<String> = b.instances.iter().map(|i| i.z.to_string()).collect();
        let shots = demos::train_split(&b.domain, 6, &exclude).map_err(|e| e.to_string())?;
        let mut series = Vec::new();
        for method in ["plahx", "llm-p", "isr-llm"] {
            let mut points = Vec::new();
            let _ = write!(md, "| {} | {method} |", b.domain.name);
            for k in 1..=6 {
                let mut v = Vec::new();
                for inst in b.instances.iter().take(n) {
                    let p = match method {
                        "plahx" => abstraction_prompt(&b.domain, &shots[..k], &inst.text),
                        "llm-p" => baselines::llm_p_prompt(&b.domain, &shots[..k], &inst.text),
                        _ => baselines::isr_prompt(&b.domain, &shots[..k], &inst.text),
                    };
                    match t.count_tokens(&p).map_err(|e| e.to_string())? {
                        Some(c) => v.push(c as f64),
                        None => return Ok(("# Token use against k\n\nThis backend cannot count tokens before answering.\n".into(), None)),
                    }
                }
                let tokens = Interval::of(&v);
                let m = tokens.as_ref().map_or(0.0, |i| i.mean);
                let _ = write!(md, " {m:.0} |");
                points.extend(tokens.map(|i| (k.to_string(), i)));
            }
            md.push('\n');
            series.push(Series {
                group: method.into(),
                points,
            });
        }
        panels.push(Panel {
            title: b.domain.name.clone(),
            y_label: "mean prompt tokens".into(),
            series,
        });
    }
    let figure = Figure {
        title: "Prompt tokens against k".into(),
        x_label: "k (demonstrations)".into(),
        categories: (1..=6).map(|k| k.to_string()).collect(),
        columns: panels.len().clamp(1, 2),
        panels,
    };
    Ok((md, Some(figure)))
}

fn speed_of(records: &[Record]) -> String {
    let live: Vec<&Record> = records
        .iter()
        .filter(|r| !r.cached && r.completion_tokens > 0)
        .collect();
    let gen_t: usize = live.iter().map(|r| r.completion_tokens).sum();
    let gen_s: f64 = live.iter().map(|r| r.generation_seconds).sum();
    let pr_t: usize = live
        .iter()
        .map(|r| r.prompt_tokens.saturating_sub(r.reused_prompt_tokens))
        .sum();
    let pr_s: f64 = live.iter().map(|r| r.prompt_seconds).sum();
    format!(
        "{} uncached answers: generation {:.1} tokens/s, prompt evaluation {:.1} tokens/s (reused prefix tokens not counted), {:.2} s/task (translation + planning, mean)",
        live.len(),
        gen_t as f64 / gen_s.max(1e-9),
        pr_t as f64 / pr_s.max(1e-9),
        mean(live.iter().map(|r| r.seconds)).unwrap_or(0.0)
    )
}

/// Times `n` PLAHX translations without the cache, prefix reuse on and then off.
fn speed_run(a: &TranslateBenchArgs, bench: &Bench, n: usize) -> Result<String, String> {
    let mut s = String::new();
    for reuse in [true, false] {
        let mut flags = a.llm.clone();
        flags.no_cache = true;
        flags.no_prefix_reuse = !reuse;
        let config = flags.config(None)?;
        let t = Translator::new(config).map_err(|e| e.to_string())?;
        let exclude: HashSet<String> = bench.instances.iter().map(|i| i.z.to_string()).collect();
        let shots = t
            .demonstrations(&bench.domain, &exclude)
            .map_err(|e| e.to_string())?;
        let mut secs = Vec::new();
        let mut tokens = (0usize, 0usize);
        let mut gen = 0.0;
        for inst in bench.instances.iter().take(n) {
            let started = Instant::now();
            let tr = t
                .translate_with(TranslateRequest {
                    domain: &bench.domain,
                    text: &inst.text,
                    demos: Some(&shots),
                    truth: None,
                    grammar: None,
                    fewer_facts: None,
                    verifier: None,
                })
                .map_err(|e| e.to_string())?;
            secs.push(started.elapsed().as_secs_f64());
            tokens.0 += tr.completion_tokens();
            tokens.1 += tr
                .attempts
                .iter()
                .map(|x| x.reused_prompt_tokens)
                .sum::<usize>();
            gen += tr
                .attempts
                .iter()
                .map(|x| x.generation_seconds)
                .sum::<f64>();
        }
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} | {:.2} | {:.1} | {} |",
            bench.domain.name,
            if reuse { "on" } else { "off" },
            mean(secs.iter().copied()).unwrap_or(0.0),
            super::baselines::median(&secs).unwrap_or(0.0),
            tokens.0 as f64 / f64::max(gen, 1e-9),
            tokens.1 / secs.len().max(1)
        );
    }
    Ok(s)
}

/// Asks `n` translations twice through a fresh cache in a temporary directory.
fn cache_run(a: &TranslateBenchArgs, bench: &Bench, n: usize) -> Result<String, String> {
    let dir = tempfile::tempdir().map_err(|e| format!("temporary cache: {e}"))?;
    let mut flags = a.llm.clone();
    flags.no_cache = false;
    let mut config = flags.config(None)?;
    config.cache_path = Some(dir.path().join("completions.sqlite"));
    let t = Translator::new(config).map_err(|e| e.to_string())?;
    let exclude: HashSet<String> = bench.instances.iter().map(|i| i.z.to_string()).collect();
    let shots = t
        .demonstrations(&bench.domain, &exclude)
        .map_err(|e| e.to_string())?;
    let mut s = String::new();
    for pass in 1..=2 {
        let started = Instant::now();
        let (mut tasks, mut hits) = (0usize, 0usize);
        for inst in bench.instances.iter().take(n) {
            let tr = t
                .translate_with(TranslateRequest {
                    domain: &bench.domain,
                    text: &inst.text,
                    demos: Some(&shots),
                    truth: None,
                    grammar: None,
                    fewer_facts: None,
                    verifier: None,
                })
                .map_err(|e| e.to_string())?;
            tasks += 1;
            hits += usize::from(tr.attempts.iter().all(|x| x.cached));
        }
        let secs = started.elapsed().as_secs_f64();
        let _ = writeln!(
            s,
            "| {} | {pass} | {tasks} | {hits} | {secs:.2} | {:.3} |",
            bench.domain.name,
            secs / tasks.max(1) as f64
        );
    }
    Ok(s)
}

pub fn run(a: TranslateBenchArgs) -> Exit {
    match run_inner(&a) {
        Ok(exit) => exit,
        Err(e) => {
            eprintln!("error: {e}");
            Exit::Failure
        }
    }
}

fn run_inner(a: &TranslateBenchArgs) -> Result<Exit, String> {
    for m in &a.methods {
        if !["plahx", "llm-p-fd", "llm-p-ff", "isr-llm"].contains(&m.as_str()) {
            return Err(format!(
                "unknown method `{m}` (expected plahx, llm-p-fd, llm-p-ff, isr-llm)"
            ));
        }
    }
    let benches: Vec<Bench> = a
        .bench
        .iter()
        .map(|d| read_index(d, a.count))
        .collect::<Result<_, _>>()?;
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let config = a.llm.config(None)?;
    let backend = config.llm;
    let oracle = backend == BackendKind::Oracle;
    let repair = config.repair > 0;
    let mut translator = Translator::new(config).map_err(|e| e.to_string())?;
    let cancel = crate::cli::interrupt_flag();
    translator.set_cancel(cancel.clone());
    let needs_fd = a.methods.iter().any(|m| m != "plahx");
    let fd = if needs_fd {
        let fd = fast_downward(&a.fast_downward)?;
        eprintln!("Fast Downward: {} ({})", fd.driver.display(), fd.found_by);
        Some(fd)
    } else {
        None
    };
    let started = Instant::now();
    let mut journal = Journal::open(a.out.join("results.jsonl"), a.resume, cancel.clone())?;
    if a.resume {
        eprintln!(
            "resuming: {} finished records in {}",
            journal.records.len(),
            a.out.join("results.jsonl").display()
        );
    }
    let mut timing = String::new();
    let mut interrupted = false;
    'benches: for b in &benches {
        let exclude: HashSet<String> = b.instances.iter().map(|i| i.z.to_string()).collect();
        let shots = translator
            .demonstrations(&b.domain, &exclude)
            .map_err(|e| e.to_string())?;
        eprintln!(
            "{}: {} instances from {}, {} demonstrations",
            b.domain.name,
            b.instances.len(),
            b.dir.display(),
            shots.len()
        );
        let mut judge = PlahxJudge {
            planner: LocalPlanner {
                config: Default::default(),
                limits: RunLimits {
                    time: Some(Duration::from_secs_f64(a.plan_time_limit)),
                    cancel: None,
                },
            },
            memo: HashMap::new(),
        };
        type MethodRun<'r> = dyn FnMut(&mut Journal) -> Result<(), String> + 'r;
        let mut run = |name: &str, f: &mut MethodRun| -> Result<(), String> {
            let (t, before) = (Instant::now(), journal.records.len());
            f(&mut journal)?;
            let _ = writeln!(
                timing,
                "| {} | {name} | {} | {:.1} |",
                b.domain.name,
                journal.records.len() - before,
                t.elapsed().as_secs_f64()
            );
            Ok(())
        };
        // Stops at the first error; Ctrl-C ends the sweep with the tables of what is done.
        let mut methods = || -> Result<(), String> {
            if a.methods.iter().any(|m| m == "plahx") {
                for &g in &switch_values("grammar", &a.grammar)? {
                    for &f in &switch_values("fewer-facts-runs", &a.fewer_facts_runs)? {
                        run(&plahx_method(g, f), &mut |j| {
                            run_plahx(&translator, b, &shots, (g, f), &mut judge, oracle, j)
                        })?;
                    }
                }
            }
            if let Some(fd) = &fd {
                if a.methods.iter().any(|m| m.starts_with("llm-p")) {
                    run("llm-p", &mut |j| {
                        let m = &a.methods;
                        run_llm_p(&translator, b, &shots, fd, m, a.fd_timeout, oracle, j)
                    })?;
                }
                if a.methods.iter().any(|m| m == "isr-llm") {
                    run("isr-llm", &mut |j| {
                        run_isr(&translator, b, &shots, fd, a.fd_timeout, oracle, j)
                    })?;
                }
            }
            Ok(())
        };
        let outcome = methods();
        match outcome {
            Err(_) if cancel.load(Ordering::SeqCst) => {
                interrupted = true;
                break 'benches;
            }
            other => other?,
        }
    }
    let records = std::mem::take(&mut journal.records);
    let total_s = started.elapsed().as_secs_f64();
    let write = |name: &str, text: &str| -> Result<(), String> {
        std::fs::write(a.out.join(name), text).map_err(|e| format!("{name}: {e}"))
    };
    write("table1_success.md", &table1(&records, repair))?;
    write("table2_tokens.md", &table2(&records))?;
    let (f2md, bars) = fig2(&records);
    write("fig2_outcomes.md", &f2md)?;
    let classes: Vec<String> = OutcomeClass::ALL.iter().map(|c| c.to_string()).collect();
    plots::write_stacked_bars(
        "Outcome classes per domain and method",
        &classes,
        &bars,
        &a.out.join("fig2_outcomes"),
    )?;
    if a.k_sweep > 0 && !oracle && !interrupted {
        let (md, figure) = k_sweep(&translator, &benches, a.k_sweep)?;
        write("tokens_vs_k.md", &md)?;
        if let Some(figure) = figure {
            plots::write(&figure, &a.out.join("tokens_vs_k"))?;
        }
    }
    let mut speed = format!(
        "# Speed\n\nBackend `{backend}`, model `{}`.\n\nMain run: {}\n\n| domain | method | tasks | wall s |\n|---|---|---|---|\n{timing}\nWhole run: {total_s:.1} s.\n",
        translator.model_id(),
        speed_of(&records)
    );
    if a.speed > 0 && backend == BackendKind::Embedded && !interrupted {
        if let Some(b) = benches
            .iter()
            .find(|b| b.domain.name == "blocks")
            .or(benches.first())
        {
            drop(translator);
            speed.push_str("\n## Prefix reuse (no completion cache, PLAHX prompt, grammar as configured)\n\n| domain | prefix reuse | mean s/task | median s/task | generation tokens/s | reused prompt tokens/task |\n|---|---|---|---|---|---|\n");
            speed.push_str(&speed_run(a, b, a.speed)?);
        }
    }
    if a.cache_check > 0 && !interrupted {
        if let Some(b) = benches
            .iter()
            .find(|b| b.domain.name == "blocks")
            .or(benches.first())
        {
            speed.push_str("\n## Completion cache (a fresh cache; pass 1 misses, pass 2 hits)\n\n| domain | pass | tasks | answered from the cache | total s | s/task |\n|---|---|---|---|---|---|\n");
            speed.push_str(&cache_run(a, b, a.cache_check)?);
        }
    }
    write("speed.md", &speed)?;
    let cmdline: Vec<String> = std::env::args().collect();
    write(
        "README.md",
        &format!(
            "# plahx bench translate\n\n```sh\n{}\n```\n\n{}Files: table1_success.md, table2_tokens.md, fig2_outcomes.md/.svg/.png, tokens_vs_k.md/.svg/.png, speed.md, results.jsonl (one line per method × instance).\n",
            cmdline.join(" "),
            if interrupted {
                format!("Interrupted (Ctrl-C) after {} records: the tables hold the finished tasks only. Rerun the same command to go on (the completion cache answers the finished tasks), or add `--resume` to keep them without asking it again.\n\n", records.len())
            } else {
                String::new()
            }
        ),
    )?;
    print!(
        "{}\n{}\n{}\n{}",
        table1(&records, repair),
        table2(&records),
        f2md,
        speed
    );
    Ok(if interrupted {
        Exit::Interrupted
    } else {
        Exit::Success
    })
}
