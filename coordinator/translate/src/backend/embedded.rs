//! The embedded backend: llama.cpp in-process (through [`super::llama`]), on a GGUF file.
//!
//! A llama.cpp context borrows its model, so both live on one worker thread that owns them and
//! answers [`Job`]s from a channel; the [`Embedded`] handle is `Send` and cheap. The worker keeps
//! the tokens currently in its KV cache: a new prompt reuses the longest common token prefix
//! (with k shared demonstrations, everything up to the query) and evaluates only the rest —
//! unless prefix reuse is off, in which case the cache is cleared for every request, so the
//! two can be timed against each other.
//!
//! Prompts are rendered with the model's own chat template when the GGUF has one
//! (SmolLM2 has ChatML), and as [`Prompt::plain`] otherwise. Sampling is greedy at temperature
//! 0, else temperature + seeded distribution; a GBNF grammar, when given, is the first sampler
//! of the chain. Generation stops at an end-of-generation token, at the token cap, at the
//! deadline, or on Ctrl-C — checked after every token, and during a prompt's evaluation by
//! llama.cpp's abort callback.

use super::llama::{Batch, Context, DecodeError, Model, Sampler, Token};
use super::{Completion, CompletionRequest, FinishReason, Llm};
use crate::config::BackendKind;
use crate::error::TranslateError;
use crate::prompt::{Message, Prompt};
use std::ffi::CString;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Tokens evaluated per `decode` call.
const BATCH: usize = 512;

fn backend_err(message: impl Into<String>) -> TranslateError {
    TranslateError::Backend {
        backend: "embedded".into(),
        message: message.into(),
    }
}

/// A request as the worker thread receives it (owned).
struct Request {
    messages: Vec<Message>,
    grammar: Option<String>,
    max_tokens: usize,
    temperature: f32,
    seed: u32,
    deadline: Instant,
    cancel: Option<Arc<AtomicBool>>,
}

enum Job {
    Count {
        messages: Vec<Message>,
        reply: Sender<Result<usize, String>>,
    },
    Complete {
        request: Request,
        reply: Sender<Result<Completion, String>>,
    },
}

/// Settings of the embedded model.
#[derive(Clone, Debug)]
pub struct EmbeddedOptions {
    /// The GGUF file.
    pub path: PathBuf,
    /// Context size in tokens (ℓ_max).
    pub context: usize,
    /// Threads (0 = all cores).
    pub threads: usize,
    /// Keep the KV cache of the shared prefix.
    pub prefix_reuse: bool,
}

/// A handle on the worker thread that owns the model.
pub struct Embedded {
    jobs: Sender<Job>,
    model_id: String,
    path: PathBuf,
}

impl std::fmt::Debug for Embedded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Embedded({})", self.path.display())
    }
}

impl Embedded {
    /// Loads the model on a new worker thread. `model_id` is what cache keys use (the file's
    /// sha256).
    pub fn load(options: EmbeddedOptions, model_id: String) -> Result<Embedded, TranslateError> {
        if !options.path.is_file() {
            return Err(TranslateError::Model(format!(
                "{} does not exist (run `plahx model fetch`, or pass --model-path FILE.gguf)",
                options.path.display()
            )));
        }
        let (jobs, inbox) = mpsc::channel::<Job>();
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(), String>>();
        let path = options.path.clone();
        std::thread::Builder::new()
            .name("plahx-llama".into())
            .spawn(move || worker(options, ready_tx, inbox))
            .map_err(|e| backend_err(format!("cannot start the model thread: {e}")))?;
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(Embedded {
                jobs,
                model_id,
                path,
            }),
            Ok(Err(e)) => Err(TranslateError::Model(e)),
            Err(_) => Err(backend_err("the model thread ended while loading")),
        }
    }

    fn ask<T>(&self, make: impl FnOnce(Sender<T>) -> Job, wait: Duration) -> Result<T, String> {
        let (tx, rx) = mpsc::channel();
        self.jobs
            .send(make(tx))
            .map_err(|_| "the model thread has ended".to_string())?;
        match rx.recv_timeout(wait) {
            Ok(v) => Ok(v),
            Err(RecvTimeoutError::Timeout) => {
                Err("no answer from the model thread within the wall-clock cap".into())
            }
            Err(RecvTimeoutError::Disconnected) => Err("the model thread has ended".into()),
        }
    }
}

impl Llm for Embedded {
    fn kind(&self) -> BackendKind {
        BackendKind::Embedded
    }

    fn model_id(&self) -> String {
        self.model_id.clone()
    }

    fn applies_grammar(&self) -> bool {
        true
    }

    fn count_prompt_tokens(&mut self, prompt: &Prompt) -> Result<Option<usize>, TranslateError> {
        let messages = prompt.messages.clone();
        let n = self
            .ask(
                |reply| Job::Count { messages, reply },
                Duration::from_secs(60),
            )
            .map_err(backend_err)?
            .map_err(backend_err)?;
        Ok(Some(n))
    }

    fn complete(&mut self, r: &CompletionRequest<'_>) -> Result<Completion, TranslateError> {
        let request = Request {
            messages: r.prompt.messages.clone(),
            grammar: r.grammar.map(str::to_string),
            max_tokens: r.max_tokens,
            temperature: r.temperature,
            seed: r.seed,
            deadline: r.deadline,
            cancel: r.cancel.clone(),
        };
        // The worker checks the deadline after every token and during prompt evaluation; the
        // extra minute is slack for a worker still busy with a previous request.
        let wait = r.deadline.saturating_duration_since(Instant::now()) + Duration::from_secs(60);
        self.ask(|reply| Job::Complete { request, reply }, wait)
            .map_err(backend_err)?
            .map_err(backend_err)
    }
}

/// The worker's state between jobs.
struct Session<'m> {
    model: &'m Model,
    ctx: Context<'m>,
    template: Option<CString>,
    /// The tokens whose keys and values are in the KV cache, in order.
    cached: Vec<Token>,
    prefix_reuse: bool,
}

fn worker(options: EmbeddedOptions, ready: Sender<Result<(), String>>, inbox: Receiver<Job>) {
    let model = match Model::load(&options.path) {
        Ok(m) => m,
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    let threads = if options.threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        options.threads
    } as i32;
    let n_ctx = options.context.min(model.n_ctx_train()).max(64) as u32;
    let ctx = match Context::new(&model, n_ctx, BATCH as u32, threads) {
        Ok(c) => c,
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    let mut session = Session {
        model: &model,
        ctx,
        template: model.chat_template(),
        cached: Vec::new(),
        prefix_reuse: options.prefix_reuse,
    };
    let _ = ready.send(Ok(()));
    for job in inbox {
        match job {
            Job::Count { messages, reply } => {
                let _ = reply.send(session.tokenize(&messages).map(|t| t.len()));
            }
            Job::Complete { request, reply } => {
                let r = session.complete(&request);
                if r.is_err() {
                    // The KV cache may hold a partial evaluation: forget it.
                    session.ctx.clear();
                    session.cached.clear();
                }
                let _ = reply.send(r);
            }
        }
    }
}

impl Session<'_> {
    fn render(&self, messages: &[Message]) -> Result<String, String> {
        let Some(t) = &self.template else {
            return Ok(Prompt {
                messages: messages.to_vec(),
            }
            .plain());
        };
        let chat: Vec<(&str, &str)> = messages
            .iter()
            .map(|m| (m.role.name(), m.content.as_str()))
            .collect();
        self.model
            .apply_chat_template(t, &chat)
            .map_err(|e| format!("the model's chat template failed: {e}"))
    }

    fn tokenize(&self, messages: &[Message]) -> Result<Vec<Token>, String> {
        self.model.tokenize(&self.render(messages)?)
    }

    /// Evaluates `tokens` at positions `from..`, logits for the last one only.
    fn evaluate(&mut self, tokens: &[Token], from: usize) -> Result<(), String> {
        let mut batch = Batch::new(BATCH);
        let mut pos = from;
        for chunk in tokens.chunks(BATCH) {
            batch.clear();
            for (i, &t) in chunk.iter().enumerate() {
                let last = pos + i + 1 == from + tokens.len();
                batch.push(t, pos + i, last)?;
            }
            self.ctx.decode(&batch).map_err(decode_failure)?;
            pos += chunk.len();
        }
        Ok(())
    }

    fn complete(&mut self, r: &Request) -> Result<Completion, String> {
        let prompt = self.tokenize(&r.messages)?;
        let n_ctx = self.ctx.n_ctx();
        if prompt.len() >= n_ctx {
            return Err(format!(
                "the prompt has {} tokens, the context {n_ctx}",
                prompt.len()
            ));
        }
        self.ctx.abort().arm(r.deadline, r.cancel.clone());
        // Reuse the common prefix, but evaluate at least the last prompt token (its logits
        // start the generation).
        let keep = if self.prefix_reuse {
            common_prefix(&self.cached, &prompt).min(prompt.len() - 1)
        } else {
            0
        };
        if keep == 0 {
            self.ctx.clear();
        } else {
            self.ctx.truncate(keep)?;
        }
        self.cached.truncate(keep);
        let started = Instant::now();
        if let Err(e) = self.evaluate(&prompt[keep..], keep) {
            // Whatever was evaluated of this prompt is in the cache but not in `cached`.
            self.ctx.clear();
            self.cached.clear();
            if !cancelled(r) && Instant::now() >= r.deadline {
                // The wall-clock cap fell inside the prompt: an empty, timed-out answer.
                return Ok(Completion {
                    text: String::new(),
                    prompt_tokens: prompt.len(),
                    completion_tokens: 0,
                    finish: FinishReason::Timeout,
                    prompt_seconds: started.elapsed().as_secs_f64(),
                    generation_seconds: 0.0,
                    reused_prompt_tokens: keep,
                    cached: false,
                });
            }
            return Err(e);
        }
        self.cached = prompt.clone();
        let prompt_seconds = started.elapsed().as_secs_f64();

        let mut sampler = Sampler::new(self.model, r.grammar.as_deref(), r.temperature, r.seed)?;
        let budget = r.max_tokens.min(n_ctx - prompt.len());
        let mut bytes = Vec::new();
        let mut generated = 0usize;
        let mut finish = FinishReason::Length;
        let gen_started = Instant::now();
        let mut batch = Batch::new(1);
        while generated < budget {
            if cancelled(r) {
                return Err("interrupted".into());
            }
            if Instant::now() >= r.deadline {
                finish = FinishReason::Timeout;
                break;
            }
            let token = sampler.sample(&self.ctx)?;
            if self.model.is_end_of_generation(token) {
                finish = FinishReason::Stop;
                break;
            }
            bytes.extend(self.model.piece(token));
            generated += 1;
            if generated == budget {
                break;
            }
            batch.clear();
            batch.push(token, self.cached.len(), true)?;
            match self.ctx.decode(&batch) {
                Ok(()) => self.cached.push(token),
                // The deadline passed while evaluating this token: the answer so far stands.
                Err(DecodeError::Aborted) if !cancelled(r) => {
                    finish = FinishReason::Timeout;
                    break;
                }
                Err(e) => return Err(decode_failure(e)),
            }
        }
        Ok(Completion {
            text: String::from_utf8_lossy(&bytes).into_owned(),
            prompt_tokens: prompt.len(),
            completion_tokens: generated,
            finish,
            prompt_seconds,
            generation_seconds: gen_started.elapsed().as_secs_f64(),
            reused_prompt_tokens: keep,
            cached: false,
        })
    }
}

fn cancelled(r: &Request) -> bool {
    r.cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed))
}

fn decode_failure(e: DecodeError) -> String {
    match e {
        DecodeError::Aborted => "interrupted (wall-clock cap or Ctrl-C) while evaluating".into(),
        DecodeError::Failed(code) => format!("llama.cpp decode failed (code {code})"),
    }
}

fn common_prefix(a: &[Token], b: &[Token]) -> usize {
    a.iter().zip(b).take_while(|(x, y)| x == y).count()
}
