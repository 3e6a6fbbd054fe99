//! `plahx translate`: the translation stage alone — the task in words → Z, checked against the
//! domain, with every round and its cost.

use super::llm::LlmFlags;
use super::solve::{error_exit, task_text, translator};
use super::{Exit, EXIT_CODES_HELP};
use clap::Args;
use plahx_translate::{TargetDomain, TranslateRequest};
use std::path::PathBuf;

/// The task both `plahx translate` and `plahx solve` read: its domain, its words, and where
/// the demonstrations come from.
#[derive(Args, Debug)]
pub struct TaskArgs {
    /// blocks, hanoi, grippers, rearrangement, or a PDDL domain file.
    #[arg(long, short = 'd')]
    pub domain: String,
    /// The task in words (`-` reads standard input).
    #[arg(required_unless_present = "task_file")]
    pub text: Option<String>,
    /// Read the task from a file (e.g. a benchmark's task.txt).
    #[arg(long, value_name = "FILE", conflicts_with = "text")]
    pub task_file: Option<PathBuf>,
    /// Demonstrations from a benchmark directory (needed for a domain file).
    #[arg(long, value_name = "DIR")]
    pub examples: Option<PathBuf>,
}

#[derive(Args, Debug)]
#[command(after_help = EXIT_CODES_HELP)]
pub struct TranslateArgs {
    #[command(flatten)]
    pub task: TaskArgs,
    /// TOML file with translation keys (`llm`, `shots`, `context`, …).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Print the translation as one JSON object.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub llm: LlmFlags,
}

pub fn run(a: TranslateArgs) -> Exit {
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
    let translator = match translator(&a.llm, a.config.as_ref()) {
        Ok(t) => t,
        Err(e) => return e,
    };
    let shots = match &a.task.examples {
        Some(dir) => {
            match plahx_translate::demos::from_dir(
                dir,
                translator.config().shots,
                &Default::default(),
            ) {
                Ok(s) => Some(s),
                Err(e) => return error_exit(&e),
            }
        }
        None => None,
    };
    let t = match translator.translate_with(TranslateRequest {
        domain: &domain,
        text: &text,
        demos: shots.as_deref(),
        truth: None,
        grammar: None,
        fewer_facts: None,
        verifier: None,
    }) {
        Ok(t) => t,
        Err(e) => return error_exit(&e),
    };
    if a.json {
        println!(
            "{}",
            serde_json::to_string(&t).expect("translations serialise")
        );
    } else {
        match (&t.z, &t.failure) {
            (Some(z), _) => {
                print!("{z}");
                eprintln!(
                    "checked: Z is a valid abstraction of domain `{}`",
                    domain.name
                );
            }
            (_, Some(f)) => {
                eprintln!("{f}");
                if let Some(d) = &f.diagnostic {
                    eprintln!("{d}");
                }
                eprintln!("model output:\n{}", t.completion());
            }
            _ => {}
        }
        eprintln!(
            "tokens: prompt {}, completion {}, total {}; rounds {}; {:.2}s",
            t.prompt_tokens(),
            t.completion_tokens(),
            t.total_tokens(),
            t.attempts.len(),
            t.seconds
        );
    }
    if t.failure.is_none() {
        Exit::Success
    } else {
        Exit::TranslationFailed
    }
}
