//! The language-model backends behind one trait, [`Llm`].
//!
//! - [`embedded`]: llama.cpp in-process (our thin [`llama`] layer over `llama-cpp-sys-2`) on a
//!   GGUF file, on a worker thread that owns the model and keeps the KV cache of the last
//!   prompt for prefix reuse;
//! - [`openai`]: any OpenAI-compatible chat-completions server over HTTP;
//! - [`oracle`]: the ground truth, so that planning can be measured on its own.
//!
//! A [`CompletionRequest`] carries the caps that make untrusted generation safe: a token cap
//! (`max_tokens`, already cut to the context budget by the caller) and a wall-clock deadline.
//! Every backend stops at either and says so in [`Completion::finish`].

#[cfg(feature = "embedded")]
pub mod embedded;
#[cfg(feature = "embedded")]
pub mod llama;
pub mod openai;
pub mod oracle;

use crate::config::BackendKind;
use crate::error::TranslateError;
use crate::prompt::Prompt;
use crate::target::TargetDomain;
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

/// Why generation stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FinishReason {
    /// The model ended its answer (or the grammar was complete).
    Stop,
    /// The token cap (or the context budget) was reached.
    Length,
    /// The wall-clock cap was reached.
    Timeout,
}

/// One completion request.
#[derive(Clone, Debug)]
pub struct CompletionRequest<'a> {
    /// The messages.
    pub prompt: &'a Prompt,
    /// A GBNF grammar the output must follow (backends that cannot apply one ignore it).
    pub grammar: Option<&'a str>,
    /// The token cap of this completion.
    pub max_tokens: usize,
    /// Sampling temperature (0 = greedy).
    pub temperature: f32,
    /// Sampling seed.
    pub seed: u32,
    /// Wall-clock deadline.
    pub deadline: Instant,
    /// Set by Ctrl-C.
    pub cancel: Option<Arc<AtomicBool>>,
    /// The domain (the oracle's reader needs it).
    pub domain: &'a TargetDomain,
    /// The expected answer, when the caller knows it (benchmarks): what the oracle returns.
    pub truth: Option<&'a str>,
}

/// A completion with what it cost.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Completion {
    /// The generated text.
    pub text: String,
    /// t(𝒫) by the backend's own tokenizer (0 for the oracle).
    pub prompt_tokens: usize,
    /// t(C(𝒫)).
    pub completion_tokens: usize,
    /// Why it stopped.
    pub finish: FinishReason,
    /// Seconds spent evaluating the prompt.
    pub prompt_seconds: f64,
    /// Seconds spent generating.
    pub generation_seconds: f64,
    /// Prompt tokens whose KV cache was reused from the previous request (embedded).
    pub reused_prompt_tokens: usize,
    /// Answered from the completion cache (no model ran).
    #[serde(default)]
    pub cached: bool,
}

/// A language model.
pub trait Llm: Send {
    /// Which backend this is.
    fn kind(&self) -> BackendKind;
    /// What identifies the model in cache keys: a file hash, or the served model's name and URL.
    fn model_id(&self) -> String;
    /// Whether [`CompletionRequest::grammar`] is applied.
    fn applies_grammar(&self) -> bool;
    /// t(𝒫) by the backend's own tokenizer, when the backend can count before answering.
    fn count_prompt_tokens(&mut self, prompt: &Prompt) -> Result<Option<usize>, TranslateError>;
    /// Generates an answer within the request's caps.
    fn complete(&mut self, request: &CompletionRequest<'_>) -> Result<Completion, TranslateError>;
}
