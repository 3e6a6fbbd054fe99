//! `plahx validate`.

use super::{load_task, report, Exit};
use clap::Args;
use plahx_core::pddl::SourceFile;
use plahx_core::validate::{validate_text, Verdict};
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(
    after_help = "Exit codes: 0 valid, 1 invalid, 2 input error (unreadable files, malformed \
PDDL, malformed plan line, unknown action or object, wrong number of arguments)."
)]
pub struct ValidateArgs {
    /// PDDL domain file.
    #[arg(long, short = 'd')]
    domain: PathBuf,
    /// PDDL problem file.
    #[arg(long, short = 'p')]
    problem: PathBuf,
    /// Plan file: one `(action arg …)` per line; `;` starts a comment.
    #[arg(long)]
    plan: PathBuf,
    /// Print one JSON object instead of a sentence.
    #[arg(long)]
    json: bool,
}

pub fn run(a: ValidateArgs) -> Exit {
    let task = match load_task(&a.domain, &a.problem) {
        Ok(t) => t,
        Err(e) => return e,
    };
    let plan = match SourceFile::read(&a.plan) {
        Ok(p) => p,
        Err(d) => {
            report(&d);
            return Exit::InputError;
        }
    };
    match validate_text(&task, &plan) {
        Ok(verdict) => {
            if a.json {
                let mut v = serde_json::to_value(&verdict).expect("verdicts serialise");
                v["valid"] = serde_json::Value::Bool(verdict.is_valid());
                println!("{v}");
            } else {
                println!("{verdict}");
            }
            if matches!(verdict, Verdict::Valid { .. }) {
                Exit::Success
            } else {
                Exit::Failure
            }
        }
        Err(d) => {
            if a.json {
                println!(
                    "{}",
                    serde_json::json!({"verdict": "input_error", "valid": null, "error": d.message, "position": d.position()})
                );
            }
            report(&d);
            Exit::InputError
        }
    }
}
