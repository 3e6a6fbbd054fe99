//! Importing SayCanPay episodes: each becomes a PDDL problem of our domain and, where it has
//! steps, a plan of our actions, checked by the core's lifted validator and against our
//! optimal length.
//!
//! This is the proof that the domains mean what the peer benchmark means: if our model of
//! BabyAI or Ravens were wrong (a precondition too strong, a missing effect, a wrong reading
//! of a sentence), an oracle plan would fail to validate, or our optimal plan would be longer
//! than the oracle's. Every episode yields an [`ImportedEpisode`]; one that cannot be read,
//! translated or validated carries an `error` naming file, line, column and episode.

use crate::measure::{measure, task_of};
use crate::saycanpay::{read_episodes, Episode};
use crate::{Domain, MappedStep, TaskText};
use plahx_core::abstraction::Abstraction;
use plahx_core::pddl::{Diagnostic, SourceFile, Span};
use plahx_core::validate::validate_text;
use rayon::prelude::*;
use serde::Serialize;
use std::io;
use std::path::Path;

/// Expansion limit of the optimal search on an imported task (they are small).
const MAX_EXPANSIONS: u64 = 2_000_000;

/// What became of one episode.
#[derive(Clone, Debug, Serialize)]
pub struct ImportedEpisode {
    /// The episode's identifier (see [`Episode::id`]).
    pub id: String,
    /// The `[Seed]` value.
    pub seed: Option<String>,
    /// 1-based line of the episode in its file.
    pub line: usize,
    /// The goal and initial observation as written.
    #[serde(skip)]
    pub task: Option<TaskText>,
    /// The abstraction Z of the task.
    #[serde(skip)]
    pub abstraction: Option<Abstraction>,
    /// The PDDL problem text.
    #[serde(skip)]
    pub problem: Option<String>,
    /// The plan file text, with each oracle step as a comment above its action.
    #[serde(skip)]
    pub plan_text: Option<String>,
    /// Number of oracle steps, without the terminating "done" step unless the domain maps it
    /// to an action (see [`crate::Scene::done_is_an_action`]); `None` without steps.
    pub oracle_length: Option<usize>,
    /// Number of actions of the translated plan.
    pub plan_length: Option<usize>,
    /// Oracle steps that map to no action (see the domain's header comment).
    pub noop_steps: usize,
    /// Whether our validator accepts the translated plan.
    pub valid: Option<bool>,
    /// Our optimal plan length.
    pub optimal_length: Option<usize>,
    /// |S| (see [`crate::measure`]).
    pub atoms: Option<usize>,
    /// |A|.
    pub ground_actions: Option<usize>,
    /// Why the episode failed: `file:line:col: episode ID: message`.
    pub error: Option<String>,
}

/// Counts over the imported episodes of one file.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct ImportSummary {
    /// Episodes read.
    pub episodes: usize,
    /// Episodes with oracle steps.
    pub with_plans: usize,
    /// Oracle plans our validator accepts.
    pub valid: usize,
    /// Episodes whose optimal length is at most the oracle's.
    pub optimal_within_oracle: usize,
    /// Oracle steps mapped to no action.
    pub noop_steps: usize,
    /// Episodes with an error.
    pub errors: usize,
}

impl ImportSummary {
    /// Sums the outcomes.
    pub fn of(episodes: &[ImportedEpisode]) -> ImportSummary {
        let mut s = ImportSummary {
            episodes: episodes.len(),
            ..Default::default()
        };
        for e in episodes {
            s.with_plans += usize::from(e.oracle_length.is_some());
            s.valid += usize::from(e.valid == Some(true));
            s.optimal_within_oracle += usize::from(matches!(
                (e.optimal_length, e.oracle_length),
                (Some(o), Some(l)) if o <= l
            ));
            s.noop_steps += e.noop_steps;
            s.errors += usize::from(e.error.is_some());
        }
        s
    }
}

impl std::fmt::Display for ImportSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} episodes, {} with oracle plans, {} valid in our domain, {} with optimal ≤ oracle length, {} no-op steps, {} errors",
            self.episodes, self.with_plans, self.valid, self.optimal_within_oracle, self.noop_steps, self.errors
        )
    }
}

fn one_line(d: &Diagnostic, episode: &Episode, src: &SourceFile) -> String {
    let at = if d.location.is_some() {
        d.position()
    } else {
        format!("{}:{}", src.name(), episode.line)
    };
    format!("{at}: episode {}: {}", episode.id, d.message)
}

fn slice(src: &SourceFile, s: Span) -> &str {
    &src.text()[s.start as usize..s.end as usize]
}

/// Imports one episode (see [`import_file`]).
pub fn import_episode(src: &SourceFile, domain: Domain, e: &Episode) -> ImportedEpisode {
    let mut out = ImportedEpisode {
        id: e.id.clone(),
        seed: e.seed.clone(),
        line: e.line,
        task: None,
        abstraction: None,
        problem: None,
        plan_text: None,
        oracle_length: (!e.steps.is_empty()).then_some(e.steps.len()),
        plan_length: None,
        noop_steps: 0,
        valid: None,
        optimal_length: None,
        atoms: None,
        ground_actions: None,
        error: None,
    };
    if let Some(d) = e.problems.first() {
        out.error = Some(one_line(d, e, src));
        return out;
    }
    let (Some(goal), Some(init)) = (e.goal, e.init) else {
        out.error = Some(format!(
            "{}:{}: episode {}: incomplete episode",
            src.name(),
            e.line,
            e.id
        ));
        return out;
    };
    out.task = Some(TaskText {
        goal: slice(src, goal).to_string(),
        init: slice(src, init).to_string(),
    });
    let scene = match domain.parse(src, goal, init) {
        Ok(s) => s,
        Err(d) => {
            out.error = Some(one_line(&d, e, src));
            return out;
        }
    };
    let z = scene.abstraction();
    let problem = z.to_problem(domain.name(), &e.id);
    out.abstraction = Some(z);
    let psrc = SourceFile::new(format!("{}/problem.pddl", e.id), problem.clone());
    out.problem = Some(problem);
    let task = match task_of(domain, &psrc) {
        Ok(t) => t,
        Err(d) => {
            out.error = Some(format!(
                "{}:{}: episode {}: the problem written for it does not check: {}",
                src.name(),
                e.line,
                e.id,
                d.message
            ));
            return out;
        }
    };
    let closing = e.done.filter(|_| scene.done_is_an_action());
    if closing.is_some() && !e.steps.is_empty() {
        out.oracle_length = Some(e.steps.len() + 1);
    }
    if !e.steps.is_empty() {
        let mut spans: Vec<Span> = e.steps.iter().map(|s| s.text).collect();
        spans.extend(closing);
        let mapped = match scene.translate(src, &spans) {
            Ok(m) => m,
            Err(d) => {
                out.error = Some(one_line(&d, e, src));
                return out;
            }
        };
        let text = plan_text(src, e, closing, &mapped);
        let actions = mapped.iter().filter(|m| m.action.is_some()).count();
        out.noop_steps = mapped.len() - actions;
        out.plan_length = Some(actions);
        let verdict = validate_text(
            &task,
            &SourceFile::new(format!("{}/oracle.plan", e.id), text.clone()),
        );
        out.plan_text = Some(text);
        match verdict {
            Ok(v) if v.is_valid() => out.valid = Some(true),
            Ok(v) => {
                out.valid = Some(false);
                out.error = Some(format!(
                    "{}:{}: episode {}: the oracle plan is not valid in our domain: {v}",
                    src.name(),
                    e.line,
                    e.id
                ));
            }
            Err(d) => {
                out.valid = Some(false);
                out.error = Some(format!(
                    "{}:{}: episode {}: the translated plan does not read: {}",
                    src.name(),
                    e.line,
                    e.id,
                    d.message
                ));
            }
        }
    }
    match measure(&task, Some(MAX_EXPANSIONS)) {
        Ok(m) => {
            out.optimal_length = Some(m.optimal_length);
            out.atoms = Some(m.atoms);
            out.ground_actions = Some(m.ground_actions);
            if let Some(l) = out.oracle_length {
                if m.optimal_length > l && out.error.is_none() {
                    out.error = Some(format!(
                        "{}:{}: episode {}: our optimal plan has {} steps, more than the oracle's {l}",
                        src.name(),
                        e.line,
                        e.id,
                        m.optimal_length
                    ));
                }
            }
        }
        Err(m) => {
            if out.error.is_none() {
                out.error = Some(format!("{}:{}: episode {}: {m}", src.name(), e.line, e.id));
            }
        }
    }
    out
}

/// The plan file: each oracle step (and the closing `done` step when it is an action) as a
/// comment, then its action (or why it has none).
fn plan_text(
    src: &SourceFile,
    e: &Episode,
    closing: Option<Span>,
    mapped: &[MappedStep],
) -> String {
    let mut steps: Vec<(u32, Span)> = e.steps.iter().map(|s| (s.number, s.text)).collect();
    if let Some(done) = closing {
        let number = e.steps.last().map_or(1, |s| s.number + 1);
        steps.push((number, done));
    }
    let mut s = format!(
        "; oracle plan of episode {} ({} steps), in the actions of our domain\n",
        e.id,
        steps.len()
    );
    let mut n = 0;
    for ((number, text), m) in steps.iter().zip(mapped) {
        s.push_str(&format!(
            "; step {}: {}\n",
            number,
            slice(src, *text).replace(';', ",")
        ));
        match &m.action {
            Some(a) => {
                s.push_str(a);
                s.push('\n');
                n += 1;
            }
            None => s.push_str(&format!(
                "; (no action: {})\n",
                m.note.as_deref().unwrap_or("the step changes nothing")
            )),
        }
    }
    s.push_str(&format!("; cost = {n} (unit cost)\n"));
    s
}

/// Imports every episode of a file, in parallel, in file order.
///
/// ```
/// use plahx_core::pddl::SourceFile;
/// use plahx_domains::{import::{import_file, ImportSummary}, Domain};
/// let src = SourceFile::new("f.txt", "[Seed] 1\n[Goal] put the red blocks in blue bowls.\n\
///     [Initial State] There is a blue bowl 1, red block 1, green block 1.\n\
///     [Step 1] put red block 1 in blue bowl 1.\n[Step 2] done placing blocks in bowls\n");
/// let eps = import_file(&src, Domain::Rearrangement);
/// assert_eq!(eps[0].error, None);
/// assert_eq!(ImportSummary::of(&eps).valid, 1);
/// assert_eq!(eps[0].optimal_length, Some(1));
/// ```
pub fn import_file(src: &SourceFile, domain: Domain) -> Vec<ImportedEpisode> {
    let episodes = read_episodes(src);
    episodes
        .par_iter()
        .map(|e| import_episode(src, domain, e))
        .collect()
}

/// Writes `dir/domain.pddl`, `dir/index.jsonl` and, per episode, `dir/<id>/problem.pddl`,
/// `task.txt`, `abstraction.txt` and `oracle.plan` (when it has steps).
pub fn write_import(dir: &Path, domain: Domain, episodes: &[ImportedEpisode]) -> io::Result<()> {
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join("domain.pddl"), domain.pddl())?;
    let mut index = String::new();
    for e in episodes {
        let edir = dir.join(&e.id);
        let mut problem = None;
        let mut plan = None;
        if e.problem.is_some() || e.task.is_some() {
            std::fs::create_dir_all(&edir)?;
        }
        if let Some(t) = &e.task {
            std::fs::write(edir.join("task.txt"), t.file_text())?;
        }
        if let Some(z) = &e.abstraction {
            std::fs::write(edir.join("abstraction.txt"), z.to_string())?;
        }
        if let Some(p) = &e.problem {
            std::fs::write(edir.join("problem.pddl"), p)?;
            problem = Some(format!("{}/problem.pddl", e.id));
        }
        if let Some(p) = &e.plan_text {
            std::fs::write(edir.join("oracle.plan"), p)?;
            plan = Some(format!("{}/oracle.plan", e.id));
        }
        let mut v = serde_json::to_value(e).map_err(io::Error::other)?;
        v["problem"] = serde_json::json!(problem);
        v["plan"] = serde_json::json!(plan);
        v["task"] = serde_json::json!(e.task.as_ref().map(|t| format!("{} {}", t.goal, t.init)));
        v["task_file"] = serde_json::json!(e.task.as_ref().map(|_| format!("{}/task.txt", e.id)));
        v["abstraction"] = serde_json::json!(e
            .abstraction
            .as_ref()
            .map(|_| format!("{}/abstraction.txt", e.id)));
        index.push_str(&v.to_string());
        index.push('\n');
    }
    std::fs::write(dir.join("index.jsonl"), index)
}
