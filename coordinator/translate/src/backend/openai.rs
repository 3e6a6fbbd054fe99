//! The OpenAI-compatible backend: `POST {url}/chat/completions` on vLLM, Ollama's `/v1`,
//! llama.cpp's `llama-server` (and `xllamacpp`), or a hosted API.
//!
//! - The request carries the messages, `temperature`, `max_tokens`, `seed` and, when a grammar
//!   is wanted, llama-server's `grammar` field (servers that do not know it ignore it; their
//!   output is checked and repaired like any other).
//! - Token usage is taken from the response's `usage`. Before a request, t(𝒫) is counted with
//!   the server's own tokenizer where it has one (llama-server: `/apply-template`, then
//!   `/tokenize`); otherwise the context check happens on the reported usage afterwards.
//! - Timeouts: every HTTP call is bounded by the request's deadline. 429 and 5xx are retried
//!   with exponential backoff (honouring `Retry-After`), within the deadline.
//! - The API key is read from the named environment variable at construction and only ever
//!   written into the `Authorization` header: no message, log line or cache key contains it.

use super::{Completion, CompletionRequest, FinishReason, Llm};
use crate::config::BackendKind;
use crate::error::TranslateError;
use crate::prompt::Prompt;
use serde_json::{json, Value};
use std::time::{Duration, Instant};
use ureq::Agent;

/// Settings of an OpenAI-compatible server.
#[derive(Clone, Debug)]
pub struct OpenAiOptions {
    /// Base URL up to and including `/v1`.
    pub url: String,
    /// The model name sent with each request.
    pub model: Option<String>,
    /// The environment variable with the API key.
    pub api_key_env: Option<String>,
    /// Retries on 429 / 5xx.
    pub retries: u32,
    /// Per-call timeout in seconds (also the cap of a whole completion).
    pub timeout: f64,
}

/// A client of one server.
pub struct OpenAi {
    agent: Agent,
    options: OpenAiOptions,
    key: Option<String>,
    /// Whether the server answered `/tokenize` (None: not tried yet).
    tokenizer: Option<bool>,
}

impl std::fmt::Debug for OpenAi {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // The key is deliberately not shown.
        write!(
            f,
            "OpenAi({}, model {:?})",
            self.options.url, self.options.model
        )
    }
}

fn err(message: impl Into<String>) -> TranslateError {
    TranslateError::Backend {
        backend: "openai".into(),
        message: message.into(),
    }
}

/// The first 300 characters of a response body, for error messages.
fn excerpt(s: &str) -> String {
    let t: String = s.chars().take(300).collect();
    if t.len() < s.len() {
        format!("{t}…")
    } else {
        t
    }
}

enum Reply {
    Json(Value),
    Status(u16, String),
    TimedOut,
}

impl OpenAi {
    /// A client; reads the API key from `api_key_env` if set (an unset variable is an error).
    pub fn new(options: OpenAiOptions) -> Result<OpenAi, TranslateError> {
        let key = match &options.api_key_env {
            Some(var) => Some(std::env::var(var).map_err(|_| {
                TranslateError::Config(format!(
                    "--api-key-env {var}: the environment variable is not set"
                ))
            })?),
            None => None,
        };
        let url = options.url.trim_end_matches('/').to_string();
        if !(url.starts_with("http://") || url.starts_with("https://")) {
            return Err(TranslateError::Config(format!(
                "--llm-url `{url}` must start with http:// or https://"
            )));
        }
        let agent: Agent = Agent::config_builder()
            .http_status_as_error(false)
            .timeout_global(Some(Duration::from_secs_f64(options.timeout)))
            .build()
            .into();
        Ok(OpenAi {
            agent,
            options: OpenAiOptions { url, ..options },
            key,
            tokenizer: None,
        })
    }

    /// The server root (the base URL without a trailing `/v1`), where llama-server keeps
    /// `/tokenize`.
    fn root(&self) -> &str {
        self.options
            .url
            .strip_suffix("/v1")
            .unwrap_or(&self.options.url)
    }

    fn post(&self, url: &str, body: &Value, deadline: Instant) -> Result<Reply, TranslateError> {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Ok(Reply::TimedOut);
        }
        let mut req = self
            .agent
            .post(url)
            .config()
            .timeout_global(Some(left))
            .build()
            .header("Content-Type", "application/json");
        if let Some(k) = &self.key {
            req = req.header("Authorization", format!("Bearer {k}"));
        }
        match req.send(body.to_string()) {
            Ok(resp) => {
                let status = resp.status().as_u16();
                let retry_after = resp
                    .headers()
                    .get("retry-after")
                    .and_then(|v| v.to_str().ok())
                    .and_then(|v| v.trim().parse::<f64>().ok());
                let text = resp
                    .into_body()
                    .read_to_string()
                    .map_err(|e| err(format!("{url}: cannot read the response: {e}")))?;
                if status == 200 {
                    serde_json::from_str(&text).map(Reply::Json).map_err(|e| {
                        err(format!(
                            "{url}: the response is not JSON ({e}): {}",
                            excerpt(&text)
                        ))
                    })
                } else {
                    let mut msg = excerpt(&text);
                    if let Some(s) = retry_after {
                        msg = format!("retry-after={s} {msg}");
                    }
                    Ok(Reply::Status(status, msg))
                }
            }
            Err(ureq::Error::Timeout(_)) => Ok(Reply::TimedOut),
            Err(e) => Err(err(format!("{url}: {e}"))),
        }
    }

    /// POST with retries on 429 and 5xx.
    fn post_retrying(
        &self,
        url: &str,
        body: &Value,
        deadline: Instant,
    ) -> Result<Reply, TranslateError> {
        let mut attempt = 0;
        loop {
            let reply = self.post(url, body, deadline)?;
            let Reply::Status(code, msg) = &reply else {
                return Ok(reply);
            };
            if !(*code == 429 || (500..600).contains(code)) || attempt >= self.options.retries {
                return Ok(reply);
            }
            let hinted = msg
                .strip_prefix("retry-after=")
                .and_then(|r| r.split_whitespace().next())
                .and_then(|s| s.parse::<f64>().ok());
            let wait = hinted.unwrap_or(0.5 * 2f64.powi(attempt as i32)).min(30.0);
            if Instant::now() + Duration::from_secs_f64(wait) >= deadline {
                return Ok(reply);
            }
            tracing::info!("{url}: HTTP {code}, retrying in {wait:.1}s");
            std::thread::sleep(Duration::from_secs_f64(wait));
            attempt += 1;
        }
    }

    fn messages(prompt: &Prompt) -> Value {
        Value::Array(
            prompt
                .messages
                .iter()
                .map(|m| json!({"role": m.role.name(), "content": m.content}))
                .collect(),
        )
    }
}

impl Llm for OpenAi {
    fn kind(&self) -> BackendKind {
        BackendKind::Openai
    }

    fn model_id(&self) -> String {
        format!(
            "{}#{}",
            self.options.url,
            self.options.model.as_deref().unwrap_or("")
        )
    }

    fn applies_grammar(&self) -> bool {
        // llama-server applies it; other servers ignore the field and the checker judges.
        true
    }

    fn count_prompt_tokens(&mut self, prompt: &Prompt) -> Result<Option<usize>, TranslateError> {
        if self.tokenizer == Some(false) {
            return Ok(None);
        }
        let deadline = Instant::now() + Duration::from_secs_f64(self.options.timeout.min(30.0));
        let root = self.root().to_string();
        let templated = self.post(
            &format!("{root}/apply-template"),
            &json!({"messages": Self::messages(prompt)}),
            deadline,
        )?;
        let Reply::Json(t) = templated else {
            self.tokenizer = Some(false);
            return Ok(None);
        };
        let Some(text) = t["prompt"].as_str() else {
            self.tokenizer = Some(false);
            return Ok(None);
        };
        let tokens = self.post(
            &format!("{root}/tokenize"),
            &json!({"content": text, "add_special": true, "parse_special": true}),
            deadline,
        )?;
        match tokens {
            Reply::Json(v) if v["tokens"].is_array() => {
                self.tokenizer = Some(true);
                Ok(v["tokens"].as_array().map(|a| a.len()))
            }
            _ => {
                self.tokenizer = Some(false);
                Ok(None)
            }
        }
    }

    fn complete(&mut self, r: &CompletionRequest<'_>) -> Result<Completion, TranslateError> {
        let mut body = json!({
            "messages": Self::messages(r.prompt),
            "temperature": r.temperature,
            "max_tokens": r.max_tokens,
            "seed": r.seed,
            "stream": false,
        });
        if let Some(m) = &self.options.model {
            body["model"] = json!(m);
        }
        if let Some(g) = r.grammar {
            body["grammar"] = json!(g);
        }
        let started = Instant::now();
        let url = format!("{}/chat/completions", self.options.url);
        let v = match self.post_retrying(&url, &body, r.deadline)? {
            Reply::Json(v) => v,
            Reply::TimedOut => {
                return Ok(Completion {
                    text: String::new(),
                    prompt_tokens: 0,
                    completion_tokens: 0,
                    finish: FinishReason::Timeout,
                    prompt_seconds: 0.0,
                    generation_seconds: started.elapsed().as_secs_f64(),
                    reused_prompt_tokens: 0,
                    cached: false,
                })
            }
            Reply::Status(code, msg) => return Err(err(format!("{url}: HTTP {code}: {msg}"))),
        };
        let choice = &v["choices"][0];
        let text = choice["message"]["content"]
            .as_str()
            .or_else(|| choice["text"].as_str())
            .ok_or_else(|| {
                err(format!(
                    "{url}: no choices[0].message.content in the response"
                ))
            })?
            .to_string();
        let finish = match choice["finish_reason"].as_str() {
            Some("length") => FinishReason::Length,
            _ => FinishReason::Stop,
        };
        let usage = |k: &str| v["usage"][k].as_u64().unwrap_or(0) as usize;
        let ms = |k: &str| v["timings"][k].as_f64().map(|x| x / 1000.0);
        let elapsed = started.elapsed().as_secs_f64();
        Ok(Completion {
            text,
            prompt_tokens: usage("prompt_tokens"),
            completion_tokens: usage("completion_tokens"),
            finish,
            prompt_seconds: ms("prompt_ms").unwrap_or(0.0),
            generation_seconds: ms("predicted_ms").unwrap_or(elapsed),
            reused_prompt_tokens: v["timings"]["cache_n"].as_u64().unwrap_or(0) as usize,
            cached: false,
        })
    }
}
