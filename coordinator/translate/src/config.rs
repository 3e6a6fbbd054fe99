//! The translation stage's settings: one [`TranslateConfig`], readable from TOML (the same keys
//! as the command-line flags, in snake_case) and overridable field by field.
//!
//! The paper fixes temperature 0, ℓ_max = 5000 and k = 6 (its Table 5 and Appendix B); those
//! are the defaults. Everything else (backend, grammar, repair, cache, prefix reuse) is this
//! implementation's, each switchable so that it can be measured on and off.

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Which language model answers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BackendKind {
    /// llama.cpp in-process on a GGUF file (default: SmolLM2-135M-Instruct).
    #[default]
    Embedded,
    /// Any OpenAI-compatible chat-completions server.
    Openai,
    /// The benchmark's ground truth (or the benchmark's own reader of its phrasing).
    Oracle,
}

impl std::str::FromStr for BackendKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "embedded" => Ok(BackendKind::Embedded),
            "openai" => Ok(BackendKind::Openai),
            "oracle" => Ok(BackendKind::Oracle),
            _ => Err(format!(
                "unknown backend `{s}` (expected embedded, openai or oracle)"
            )),
        }
    }
}

impl std::fmt::Display for BackendKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BackendKind::Embedded => "embedded",
            BackendKind::Openai => "openai",
            BackendKind::Oracle => "oracle",
        })
    }
}

/// Every setting of the translation stage.
///
/// ```
/// use plahx_translate::{BackendKind, TranslateConfig};
/// let c = TranslateConfig::from_toml("llm = \"oracle\"\nshots = 3\ncontext = 8000\n").unwrap();
/// assert_eq!((c.llm, c.shots, c.context), (BackendKind::Oracle, 3, 8000));
/// assert_eq!(c.temperature, 0.0);
/// assert!(TranslateConfig::from_toml("shots = -1").is_err());
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TranslateConfig {
    /// The backend (`--llm`).
    pub llm: BackendKind,
    /// embedded: the GGUF file (`--model-path`; default: the fetched SmolLM2-135M-Instruct).
    pub model_path: Option<PathBuf>,
    /// openai: the server's base URL, up to and including `/v1` (`--llm-url`).
    pub llm_url: Option<String>,
    /// openai: the model name sent with each request (`--model`).
    pub model: Option<String>,
    /// openai: the environment variable holding the API key (`--api-key-env`); the key itself
    /// is never stored, printed or logged.
    pub api_key_env: Option<String>,
    /// Wall-clock cap of one completion in seconds (`--llm-timeout`), embedded included.
    pub llm_timeout: f64,
    /// openai: retries on 429 and 5xx, with exponential backoff.
    pub retries: u32,
    /// k, the number of demonstrations (`--shots`) [paper: 6].
    pub shots: usize,
    /// Sampling temperature (`--temperature`) [paper: 0].
    pub temperature: f32,
    /// ℓ_max, the context budget t(𝒫) + t(C(𝒫)) in tokens (`--context`) [paper: 5000].
    pub context: usize,
    /// Token cap of one completion (`--max-tokens`); the context budget may cut it shorter.
    pub max_tokens: usize,
    /// Grammar-constrained decoding from a GBNF generated from the domain (`--no-grammar`).
    pub grammar: bool,
    /// R: rounds in which checker or planner errors go back to the model (`--repair`).
    pub repair: usize,
    /// The completion cache (`--no-cache`).
    pub cache: bool,
    /// Where the cache lives (default: the user's cache directory).
    pub cache_path: Option<PathBuf>,
    /// embedded: keep the KV cache of the shared prompt prefix between requests
    /// (`--no-prefix-reuse`).
    pub prefix_reuse: bool,
    /// Let Z omit facts the domain's invariants determine (the demonstrations omit them too)
    /// and complete them mechanically before checking (`--fewer-facts`; see `facts.rs`).
    pub complete_facts: bool,
    /// embedded: threads (0 = all cores).
    pub threads: usize,
    /// Sampling seed (only matters at temperature > 0).
    pub seed: u32,
}

impl Default for TranslateConfig {
    fn default() -> Self {
        TranslateConfig {
            llm: BackendKind::Embedded,
            model_path: None,
            llm_url: None,
            model: None,
            api_key_env: None,
            llm_timeout: 120.0,
            retries: 3,
            shots: 6,
            temperature: 0.0,
            context: 5000,
            max_tokens: 512,
            grammar: true,
            repair: 0,
            cache: true,
            cache_path: None,
            prefix_reuse: true,
            complete_facts: false,
            threads: 0,
            seed: 0,
        }
    }
}

/// The settings one request may choose on a shared translator (a coordinator serving
/// `plahx solve --cluster`): they change the prompt, the decoding and the loop, never which
/// model is loaded or where it runs, so one loaded backend serves them all.
pub const REQUEST_KEYS: [&str; 7] = [
    "shots",
    "temperature",
    "max_tokens",
    "grammar",
    "repair",
    "complete_facts",
    "seed",
];

impl TranslateConfig {
    /// This config with a request's settings (a TOML table of [`REQUEST_KEYS`]) laid over it;
    /// any other key is refused by name.
    ///
    /// ```
    /// use plahx_translate::{BackendKind, TranslateConfig};
    /// let served = TranslateConfig { llm: BackendKind::Oracle, ..Default::default() };
    /// let c = served.with_request("shots = 2\nrepair = 1\n").unwrap();
    /// assert_eq!((c.llm, c.shots, c.repair), (BackendKind::Oracle, 2, 1));
    /// assert!(served.with_request("model_path = \"x.gguf\"").unwrap_err().contains("model_path"));
    /// ```
    pub fn with_request(&self, settings: &str) -> Result<TranslateConfig, String> {
        let request: toml::Table = toml::from_str(settings).map_err(|e| e.to_string())?;
        if let Some(key) = request.keys().find(|k| !REQUEST_KEYS.contains(&k.as_str())) {
            return Err(format!(
                "`{key}` is the translator's own setting and cannot be chosen per request \
                 (per request: {})",
                REQUEST_KEYS.join(", ")
            ));
        }
        let mut merged = match toml::Value::try_from(self).map_err(|e| e.to_string())? {
            toml::Value::Table(t) => t,
            _ => unreachable!("a struct serialises to a table"),
        };
        merged.extend(request);
        let c: TranslateConfig = toml::Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| e.to_string())?;
        c.check()?;
        Ok(c)
    }

    /// Reads a TOML table of these keys; unknown keys are errors.
    pub fn from_toml(text: &str) -> Result<TranslateConfig, String> {
        let c: TranslateConfig = toml::from_str(text).map_err(|e| e.to_string())?;
        c.check()?;
        Ok(c)
    }

    /// Rejects settings no run can use, naming the field.
    pub fn check(&self) -> Result<(), String> {
        if !(self.llm_timeout.is_finite() && self.llm_timeout > 0.0) {
            return Err(format!(
                "llm_timeout must be a positive number of seconds, not {}",
                self.llm_timeout
            ));
        }
        if !(self.temperature.is_finite() && (0.0..=2.0).contains(&self.temperature)) {
            return Err(format!(
                "temperature must lie in [0, 2], not {}",
                self.temperature
            ));
        }
        if self.context < 64 {
            return Err(format!(
                "context (ℓ_max) must be at least 64 tokens, not {}",
                self.context
            ));
        }
        if self.max_tokens == 0 {
            return Err("max_tokens must be at least 1".into());
        }
        if self.shots > 32 {
            return Err(format!("shots must be at most 32, not {}", self.shots));
        }
        if self.repair > 10 {
            return Err(format!(
                "repair must be at most 10 rounds, not {}",
                self.repair
            ));
        }
        if self.llm == BackendKind::Openai && self.llm_url.is_none() {
            return Err(
                "the openai backend needs llm_url (--llm-url), e.g. http://127.0.0.1:8080/v1"
                    .into(),
            );
        }
        Ok(())
    }
}
