//! The oracle backend: the ground truth instead of a model, so that the planning stage and the
//! harness can be measured on their own.
//!
//! With a known answer (a benchmark instance: [`CompletionRequest::truth`]) it returns that. On
//! a task typed by a user it reads the text with the benchmark's own reader of its phrasing
//! (`plahx_domains::Domain::parse`), which is exact on the benchmark's language and refuses
//! anything else with a located error — the oracle never guesses.

use super::{Completion, CompletionRequest, FinishReason, Llm};
use crate::config::BackendKind;
use crate::error::TranslateError;
use crate::prompt::Prompt;
use plahx_core::pddl::{SourceFile, Span};
use plahx_domains::generate::task_spans;

/// The oracle.
#[derive(Debug, Default)]
pub struct Oracle;

/// The goal and observation spans of a task text: SayCanPay's `[Goal]` / `[Initial State]`
/// tags when present, else the first sentence and the rest.
pub fn goal_and_observation(text: &str) -> Option<(Span, Span)> {
    if let Some(spans) = task_spans(text) {
        return Some(spans);
    }
    let end = text.find('.')? + 1;
    let rest = text[end..].trim_start();
    let start = text.len() - rest.len();
    Some((
        Span::new(0, end),
        Span::new(start, start + rest.trim_end().len()),
    ))
}

impl Oracle {
    fn read(request: &CompletionRequest<'_>) -> Result<String, TranslateError> {
        let text = request.prompt.query();
        let Some(domain) = request.domain.builtin else {
            return Err(TranslateError::Backend {
                backend: "oracle".into(),
                message: format!(
                    "no ground truth is known for domain `{}` (the oracle reads only the \
                     benchmark's four domains, or answers benchmark instances)",
                    request.domain.name
                ),
            });
        };
        let src = SourceFile::new("task", text.to_string());
        let (goal, init) = goal_and_observation(text).ok_or_else(|| {
            TranslateError::BadTask("the oracle needs a goal sentence ending in `.`".into())
        })?;
        let scene = domain
            .parse(&src, goal, init)
            .map_err(|d| TranslateError::Backend {
                backend: "oracle".into(),
                message: format!(
                    "the benchmark's reader cannot read this task (the oracle knows only the \
                 benchmark's phrasing):\n{d}"
                ),
            })?;
        Ok(scene.abstraction().to_string())
    }
}

impl Llm for Oracle {
    fn kind(&self) -> BackendKind {
        BackendKind::Oracle
    }

    fn model_id(&self) -> String {
        "oracle".into()
    }

    fn applies_grammar(&self) -> bool {
        false
    }

    fn count_prompt_tokens(&mut self, _prompt: &Prompt) -> Result<Option<usize>, TranslateError> {
        Ok(None)
    }

    fn complete(&mut self, request: &CompletionRequest<'_>) -> Result<Completion, TranslateError> {
        let text = match request.truth {
            Some(t) => t.to_string(),
            None => Self::read(request)?,
        };
        Ok(Completion {
            text,
            prompt_tokens: 0,
            completion_tokens: 0,
            finish: FinishReason::Stop,
            prompt_seconds: 0.0,
            generation_seconds: 0.0,
            reused_prompt_tokens: 0,
            cached: false,
        })
    }
}
