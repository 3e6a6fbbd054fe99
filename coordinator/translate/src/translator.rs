//! The [`Translator`]: task text → checked Z, with the context budget, the cache, the grammar
//! and the repair loop.
//!
//! One call of [`Translator::translate_with`]:
//! 1. refuse an empty or absurd text ([`check_text`]);
//! 2. build 𝒫 from the demonstrations and the query;
//! 3. [`Translator::ask`]: count t(𝒫) with the backend's tokenizer — over ℓ_max is a context
//!    overflow without a call — cut the token cap to ℓ_max − t(𝒫), answer from the cache or
//!    the model within the wall-clock cap, and judge overflow on the reported usage;
//! 4. read Z out of the completion and check it against the domain (`abstraction::check`);
//!    a failure is classified with its position in the completion;
//! 5. optionally let a caller's verifier (the planner) judge the checked task;
//! 6. while rounds are left (R = `repair`), send checker or planner errors back to the model.
//!
//! Every round is kept as an [`Attempt`], so first-shot and repaired results are both known.

#[cfg(feature = "embedded")]
use crate::backend::embedded::{Embedded, EmbeddedOptions};
use crate::backend::openai::{OpenAi, OpenAiOptions};
use crate::backend::oracle::Oracle;
use crate::backend::{Completion, CompletionRequest, FinishReason, Llm};
use crate::cache::CompletionCache;
use crate::config::{BackendKind, TranslateConfig};
use crate::demos::{self, Demonstration};
use crate::error::{Failure, OutcomeClass, TranslateError};
use crate::extract::{self, Form};
use crate::facts::FactCompletion;
use crate::grammar;
#[cfg(feature = "embedded")]
use crate::models;
use crate::prompt::{abstraction_prompt_with, Prompt};
use crate::target::TargetDomain;
use plahx_core::abstraction::{self, Abstraction};
use plahx_core::pddl::LiftedTask;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The longest task text accepted, in characters.
pub const MAX_TASK_CHARS: usize = 20_000;

/// One round: what was asked, what came back, and how it was judged.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Attempt {
    /// The raw completion.
    pub completion: String,
    /// The Z (or PDDL) read out of it.
    pub extracted: String,
    /// `None` when it checked (and the verifier, if any, accepted it).
    pub failure: Option<Failure>,
    /// t(𝒫) of this round.
    pub prompt_tokens: usize,
    /// t(C(𝒫)) of this round.
    pub completion_tokens: usize,
    /// The token cap this round ran under.
    pub max_tokens: usize,
    /// Why generation stopped (`None`: no model was asked, the prompt alone overflowed).
    pub finish: Option<FinishReason>,
    /// Prompt evaluation seconds.
    pub prompt_seconds: f64,
    /// Generation seconds.
    pub generation_seconds: f64,
    /// Prompt tokens reused from the KV cache.
    pub reused_prompt_tokens: usize,
    /// Answered from the completion cache.
    pub cached: bool,
    /// Facts the invariants determined and the checker added (fewer-facts mode).
    #[serde(default)]
    pub completed_facts: usize,
}

/// The result of translating one task.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Translation {
    /// The domain's name.
    pub domain: String,
    /// The checked Z, when the last round checked.
    pub z: Option<Abstraction>,
    /// The last round's failure (`None`: Z checked).
    pub failure: Option<Failure>,
    /// Every round, first-shot first.
    pub attempts: Vec<Attempt>,
    /// Wall-clock seconds of the whole translation.
    pub seconds: f64,
    /// The checked task (not serialised: it repeats the domain).
    #[serde(skip)]
    pub task: Option<LiftedTask>,
}

impl Translation {
    /// The last round's raw completion.
    pub fn completion(&self) -> &str {
        self.attempts
            .last()
            .map(|a| a.completion.as_str())
            .unwrap_or("")
    }

    /// t(𝒫) + t(C(𝒫)) summed over every round: the tokens this translation cost.
    pub fn total_tokens(&self) -> usize {
        self.attempts
            .iter()
            .map(|a| a.prompt_tokens + a.completion_tokens)
            .sum()
    }

    /// t(𝒫) of the first round.
    pub fn prompt_tokens(&self) -> usize {
        self.attempts.first().map_or(0, |a| a.prompt_tokens)
    }

    /// t(C(𝒫)) summed over every round.
    pub fn completion_tokens(&self) -> usize {
        self.attempts.iter().map(|a| a.completion_tokens).sum()
    }

    /// Whether the first round checked (before any repair).
    pub fn first_shot_checked(&self) -> bool {
        self.attempts.first().is_some_and(|a| a.failure.is_none())
    }
}

/// Judges a checked task (the planner); `Err(feedback)` fails the round.
pub type Verifier<'v> = dyn FnMut(&LiftedTask) -> Result<(), String> + 'v;

/// What to translate, with the optional parts a benchmark or the planner supplies.
pub struct TranslateRequest<'a> {
    /// The target domain.
    pub domain: &'a TargetDomain,
    /// u_query.
    pub text: &'a str,
    /// The demonstrations (`None`: the first k of the train split).
    pub demos: Option<&'a [Demonstration]>,
    /// The expected Z, for the oracle backend.
    pub truth: Option<&'a str>,
    /// Grammar decoding for this request (`None`: as configured).
    pub grammar: Option<bool>,
    /// Fewer facts to write for this request (`None`: as configured, `complete_facts`).
    pub fewer_facts: Option<bool>,
    /// Judges a checked task (the planner): `Err(feedback)` makes the round fail as
    /// plan-invalid and, with rounds left, sends the feedback back to the model.
    pub verifier: Option<&'a mut Verifier<'a>>,
}

/// A completion with its context-budget verdict.
#[derive(Clone, Debug)]
pub struct Answer {
    /// The completion (`text` empty when the prompt alone overflowed).
    pub completion: Completion,
    /// The token cap the request ran under.
    pub max_tokens: usize,
    /// t(𝒫) + t(C(𝒫)) > ℓ_max, or generation stopped at the budget ℓ_max − t(𝒫).
    pub overflow: bool,
    /// No model was asked: t(𝒫) alone reached ℓ_max.
    pub skipped: bool,
}

/// Translates tasks with one backend; `Send + Sync`, so a daemon can share it.
pub struct Translator {
    config: TranslateConfig,
    // Shared with the translators `for_request` derives, so one loaded model serves them all.
    llm: Arc<Mutex<Box<dyn Llm>>>,
    cache: Option<Arc<Mutex<CompletionCache>>>,
    cancel: Option<Arc<AtomicBool>>,
}

impl std::fmt::Debug for Translator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Translator({})", self.config.llm)
    }
}

/// Refuses an empty or absurd task text with a clear message.
///
/// ```
/// use plahx_translate::translator::check_text;
/// assert!(check_text("Stack 2 red blocks. I have 2 red blocks (b1, b2).").is_ok());
/// assert!(check_text("   ").is_err());
/// assert!(check_text("12345 !!!").is_err());
/// ```
pub fn check_text(text: &str) -> Result<(), TranslateError> {
    let t = text.trim();
    if t.is_empty() {
        return Err(TranslateError::BadTask("the task text is empty".into()));
    }
    if t.chars().count() > MAX_TASK_CHARS {
        return Err(TranslateError::BadTask(format!(
            "the task text has {} characters; at most {MAX_TASK_CHARS} are accepted",
            t.chars().count()
        )));
    }
    if let Some((i, c)) = t
        .char_indices()
        .find(|(_, c)| c.is_control() && !c.is_whitespace())
    {
        return Err(TranslateError::BadTask(format!(
            "the task text contains a control character U+{:04X} at byte {i} (binary input?)",
            c as u32
        )));
    }
    if t.chars().filter(|c| c.is_alphabetic()).count() < 3 {
        return Err(TranslateError::BadTask(
            "the task text has no words: describe the task in a sentence".into(),
        ));
    }
    Ok(())
}

impl Translator {
    /// A translator with the backend `config.llm` (the embedded model is loaded here, and the
    /// default model fetched when it is missing).
    pub fn new(config: TranslateConfig) -> Result<Translator, TranslateError> {
        config.check().map_err(TranslateError::Config)?;
        let cache = if config.cache {
            let path = config
                .cache_path
                .clone()
                .unwrap_or_else(CompletionCache::default_path);
            Some(CompletionCache::open(&path)?)
        } else {
            None
        };
        let llm: Box<dyn Llm> = match config.llm {
            BackendKind::Oracle => Box::new(Oracle),
            BackendKind::Openai => Box::new(OpenAi::new(OpenAiOptions {
                url: config.llm_url.clone().unwrap_or_default(),
                model: config.model.clone(),
                api_key_env: config.api_key_env.clone(),
                retries: config.retries,
                timeout: config.llm_timeout,
            })?),
            #[cfg(not(feature = "embedded"))]
            BackendKind::Embedded => {
                return Err(TranslateError::Config(
                    "this build has no embedded backend (built without the `embedded` \
                     feature): use --llm openai or --llm oracle"
                        .into(),
                ))
            }
            #[cfg(feature = "embedded")]
            BackendKind::Embedded => {
                let path = match &config.model_path {
                    Some(p) => p.clone(),
                    None => models::ensure_default()?,
                };
                let id = match &cache {
                    Some(c) => c.file_hash(&path)?,
                    None => models::sha256_file(&path)
                        .map_err(|e| TranslateError::Model(format!("{}: {e}", path.display())))?,
                };
                Box::new(Embedded::load(
                    EmbeddedOptions {
                        path,
                        context: config.context,
                        threads: config.threads,
                        prefix_reuse: config.prefix_reuse,
                    },
                    id,
                )?)
            }
        };
        Ok(Translator {
            config,
            llm: Arc::new(Mutex::new(llm)),
            cache: cache.map(|c| Arc::new(Mutex::new(c))),
            cancel: None,
        })
    }

    /// A translator on a backend built elsewhere (the cache follows `config`).
    pub fn with_backend(
        config: TranslateConfig,
        llm: Box<dyn Llm>,
    ) -> Result<Translator, TranslateError> {
        config.check().map_err(TranslateError::Config)?;
        let cache = if config.cache {
            let path = config
                .cache_path
                .clone()
                .unwrap_or_else(CompletionCache::default_path);
            Some(Arc::new(Mutex::new(CompletionCache::open(&path)?)))
        } else {
            None
        };
        Ok(Translator {
            config,
            llm: Arc::new(Mutex::new(llm)),
            cache,
            cancel: None,
        })
    }

    /// A translator on this one's backend and cache under a request's settings (TOML of
    /// [`crate::config::REQUEST_KEYS`]), with `cancel` as its own Ctrl-C flag: a daemon loads
    /// the model once and serves requests that differ in k, R, grammar or temperature.
    pub fn for_request(
        &self,
        settings: &str,
        cancel: Arc<AtomicBool>,
    ) -> Result<Translator, TranslateError> {
        Ok(Translator {
            config: self
                .config
                .with_request(settings)
                .map_err(TranslateError::Config)?,
            llm: self.llm.clone(),
            cache: self.cache.clone(),
            cancel: Some(cancel),
        })
    }

    /// Ctrl-C: requests stop at the next token once the flag is set.
    pub fn set_cancel(&mut self, flag: Arc<AtomicBool>) {
        self.cancel = Some(flag);
    }

    /// The settings.
    pub fn config(&self) -> &TranslateConfig {
        &self.config
    }

    /// The backend's model identity (file hash or server and model name).
    pub fn model_id(&self) -> String {
        self.lock().model_id()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Box<dyn Llm>> {
        // A panic while holding the lock would be a bug in a backend; the state it guards (a
        // channel handle or an HTTP agent) stays usable, so the poison is ignored.
        self.llm.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// t(𝒫) by the backend's tokenizer, when it can count.
    pub fn count_tokens(&self, prompt: &Prompt) -> Result<Option<usize>, TranslateError> {
        self.lock().count_prompt_tokens(prompt)
    }

    /// Asks the model once, within the context budget ℓ_max, the token cap and the
    /// wall-clock cap, through the cache.
    pub fn ask(
        &self,
        domain: &TargetDomain,
        prompt: &Prompt,
        grammar: Option<&str>,
        truth: Option<&str>,
        max_tokens: usize,
    ) -> Result<Answer, TranslateError> {
        if self
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
        {
            return Err(TranslateError::Cancelled);
        }
        let ctx = self.config.context;
        let mut llm = self.lock();
        let counted = llm.count_prompt_tokens(prompt)?;
        if let Some(t) = counted {
            if t >= ctx {
                return Ok(Answer {
                    completion: Completion {
                        text: String::new(),
                        prompt_tokens: t,
                        completion_tokens: 0,
                        finish: FinishReason::Length,
                        prompt_seconds: 0.0,
                        generation_seconds: 0.0,
                        reused_prompt_tokens: 0,
                        cached: false,
                    },
                    max_tokens: 0,
                    overflow: true,
                    skipped: true,
                });
            }
        }
        let cap = match counted {
            Some(t) => max_tokens.min(ctx - t),
            None => max_tokens,
        };
        let grammar = grammar.filter(|_| llm.applies_grammar());
        let request = CompletionRequest {
            prompt,
            grammar,
            max_tokens: cap,
            temperature: self.config.temperature,
            seed: self.config.seed,
            deadline: Instant::now() + Duration::from_secs_f64(self.config.llm_timeout),
            cancel: self.cancel.clone(),
            domain,
            truth,
        };
        let key = CompletionCache::key(&llm.kind().to_string(), &llm.model_id(), &request);
        let cached = match (&self.cache, llm.kind()) {
            // The oracle's answers cost nothing and depend on the truth, not the prompt.
            (Some(c), k) if k != BackendKind::Oracle => {
                c.lock().unwrap_or_else(|p| p.into_inner()).get(&key)?
            }
            _ => None,
        };
        let completion = match cached {
            Some(mut c) => {
                c.cached = true;
                c
            }
            None => {
                let c = llm.complete(&request)?;
                if let (Some(cache), true) = (&self.cache, llm.kind() != BackendKind::Oracle) {
                    // A timed-out answer depends on the machine's load: never cache it.
                    if c.finish != FinishReason::Timeout {
                        cache
                            .lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .put(&key, &c)?;
                    }
                }
                c
            }
        };
        let used = completion.prompt_tokens + completion.completion_tokens;
        let budget_bound = cap < max_tokens && completion.finish == FinishReason::Length;
        Ok(Answer {
            overflow: used > ctx || (budget_bound && llm.kind() != BackendKind::Oracle),
            completion,
            max_tokens: cap,
            skipped: false,
        })
    }

    /// The grammar of Z for this domain and query, when grammar decoding is on.
    pub fn grammar_for(
        &self,
        domain: &TargetDomain,
        shots: &[Demonstration],
        query: &str,
        on: Option<bool>,
    ) -> Option<String> {
        if !on.unwrap_or(self.config.grammar) {
            return None;
        }
        let names: Option<Vec<String>> = grammar::names_follow_text(shots)
            .then(|| grammar::text_identifiers(query).into_iter().collect());
        Some(grammar::abstraction_grammar(
            &domain.model,
            names.as_deref(),
        ))
    }

    /// The first k train-split demonstrations for `domain`, none of whose Z is in `exclude`.
    pub fn demonstrations(
        &self,
        domain: &TargetDomain,
        exclude: &HashSet<String>,
    ) -> Result<Vec<Demonstration>, TranslateError> {
        if self.config.shots == 0 {
            return Ok(Vec::new());
        }
        demos::train_split(domain, self.config.shots, exclude)
    }

    /// Translates a task with the train split's demonstrations and no planner feedback.
    pub fn translate(
        &self,
        domain: &TargetDomain,
        text: &str,
    ) -> Result<Translation, TranslateError> {
        self.translate_with(TranslateRequest {
            domain,
            text,
            demos: None,
            truth: None,
            grammar: None,
            fewer_facts: None,
            verifier: None,
        })
    }

    /// Translates a task (see the module comment).
    pub fn translate_with(
        &self,
        mut req: TranslateRequest<'_>,
    ) -> Result<Translation, TranslateError> {
        check_text(req.text)?;
        let started = Instant::now();
        let owned;
        let shots: &[Demonstration] = match req.demos {
            Some(d) => d,
            None => {
                owned = self.demonstrations(req.domain, &HashSet::new())?;
                &owned
            }
        };
        let shots = &shots[..shots.len().min(self.config.shots)];
        let fewer = req.fewer_facts.unwrap_or(self.config.complete_facts);
        let completion = fewer.then(|| FactCompletion::new(&req.domain.model));
        let short_shots = completion
            .as_ref()
            .and_then(|fc| fc.shorten(&req.domain.model, shots));
        let shots = short_shots.as_deref().unwrap_or(shots);
        let text = req.text.trim();
        let grammar = self.grammar_for(req.domain, shots, text, req.grammar);
        let mut prompt = abstraction_prompt_with(req.domain, shots, text, short_shots.is_some());
        let mut attempts = Vec::new();
        let mut result = None;
        for round in 0..=self.config.repair {
            let answer = self.ask(
                req.domain,
                &prompt,
                grammar.as_deref(),
                req.truth,
                self.config.max_tokens,
            )?;
            let (attempt, task) = judge_z(
                req.domain,
                &answer,
                completion.as_ref(),
                req.verifier.as_deref_mut(),
            );
            let retry = match &attempt.failure {
                Some(f) if round < self.config.repair => match f.class {
                    OutcomeClass::SyntaxError | OutcomeClass::PlanInvalid => Some(feedback(f)),
                    _ => None,
                },
                _ => None,
            };
            let completion = attempt.completion.clone();
            attempts.push(attempt);
            result = task;
            match retry {
                Some(fb) => prompt = prompt.with_feedback(&completion, &fb),
                None => break,
            }
        }
        let failure = attempts.last().and_then(|a| a.failure.clone());
        let task = if failure.is_none() { result } else { None };
        Ok(Translation {
            domain: req.domain.name.clone(),
            z: task.as_ref().map(Abstraction::from_task),
            failure,
            attempts,
            seconds: started.elapsed().as_secs_f64(),
            task,
        })
    }
}

/// What a repair round tells the model.
fn feedback(f: &Failure) -> String {
    match f.class {
        OutcomeClass::PlanInvalid => format!(
            "The planner could not solve the task you wrote: {}. Check the initial state and \
             the goal against the task description.",
            f.message
        ),
        _ => match &f.position {
            Some(p) => format!("Your answer is not a valid Z: {} (at {p}).", f.message),
            None => format!("Your answer is not a valid Z: {}.", f.message),
        },
    }
}

/// An attempt from an answer, with its class: overflow, truncation, check, verifier.
fn judge_z<'v>(
    domain: &TargetDomain,
    answer: &Answer,
    completion: Option<&FactCompletion>,
    verifier: Option<&mut Verifier<'v>>,
) -> (Attempt, Option<LiftedTask>) {
    let c = &answer.completion;
    let src = extract::region(&c.text, Form::Sections);
    let mut attempt = Attempt {
        completion: c.text.clone(),
        extracted: src.text().trim().to_string(),
        failure: None,
        prompt_tokens: c.prompt_tokens,
        completion_tokens: c.completion_tokens,
        max_tokens: answer.max_tokens,
        finish: (!answer.skipped).then_some(c.finish),
        prompt_seconds: c.prompt_seconds,
        generation_seconds: c.generation_seconds,
        reused_prompt_tokens: c.reused_prompt_tokens,
        cached: c.cached,
        completed_facts: 0,
    };
    if answer.overflow {
        attempt.failure = Some(Failure::new(
            OutcomeClass::ContextOverflow,
            format!(
                "t(𝒫) + t(C(𝒫)) = {} + {} exceeds the context ℓ_max",
                c.prompt_tokens, c.completion_tokens
            ),
        ));
        return (attempt, None);
    }
    if c.text.trim().is_empty() {
        let why = match c.finish {
            FinishReason::Timeout => "no answer within the wall-clock cap (--llm-timeout)",
            _ => "the model's answer is empty",
        };
        attempt.failure = Some(Failure::new(OutcomeClass::SyntaxError, why));
        return (attempt, None);
    }
    match abstraction::check(&domain.model, &src) {
        Ok((mut task, _warnings)) => {
            if let Some(fc) = completion {
                attempt.completed_facts = fc.complete(&mut task);
            }
            if let Some(v) = verifier {
                if let Err(msg) = v(&task) {
                    attempt.failure = Some(Failure::new(OutcomeClass::PlanInvalid, msg));
                    return (attempt, Some(task));
                }
            }
            (attempt, Some(task))
        }
        Err(d) => {
            let mut f = Failure::at(OutcomeClass::SyntaxError, &d);
            match c.finish {
                FinishReason::Length => {
                    f.message = format!(
                        "the answer was cut off at the token cap ({} tokens): {}",
                        c.completion_tokens, f.message
                    )
                }
                FinishReason::Timeout => {
                    f.message = format!(
                        "the answer was cut off by the wall-clock cap: {}",
                        f.message
                    )
                }
                FinishReason::Stop => {}
            }
            attempt.failure = Some(f);
            (attempt, None)
        }
    }
}
