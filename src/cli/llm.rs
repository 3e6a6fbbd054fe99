//! The translation flags shared by `solve`, `translate` and `bench translate`, and the config
//! file they share with the planner: one TOML file may hold Table 5's planning keys and the
//! translation keys (`llm`, `shots`, `temperature`, `context`, …) side by side.

use clap::Args;
use plahx_translate::{BackendKind, TranslateConfig};
use std::path::{Path, PathBuf};

/// Language-model flags. A flag overrides the config file, which overrides the defaults.
#[derive(Args, Debug, Default, Clone)]
#[command(next_help_heading = "Translation (language model)")]
pub struct LlmFlags {
    /// Backend: embedded (llama.cpp in-process, default), openai (any OpenAI-compatible
    /// server), oracle (the benchmark's ground truth / reader of its phrasing).
    #[arg(long, value_name = "BACKEND")]
    pub llm: Option<BackendKind>,
    /// embedded: the GGUF file [default: SmolLM2-135M-Instruct, fetched on first use].
    #[arg(long, value_name = "FILE.gguf")]
    pub model_path: Option<PathBuf>,
    /// openai: the server's base URL, e.g. http://127.0.0.1:8080/v1.
    #[arg(long, value_name = "URL")]
    pub llm_url: Option<String>,
    /// openai: the model name to request.
    #[arg(long, value_name = "NAME")]
    pub model: Option<String>,
    /// openai: the environment variable holding the API key (never printed).
    #[arg(long, value_name = "VAR")]
    pub api_key_env: Option<String>,
    /// Wall-clock cap of one completion in seconds [default: 120].
    #[arg(long, value_name = "S")]
    pub llm_timeout: Option<f64>,
    /// k: demonstrations in the prompt [paper: 6].
    #[arg(long, value_name = "K")]
    pub shots: Option<usize>,
    /// Sampling temperature [paper: 0].
    #[arg(long, value_name = "T")]
    pub temperature: Option<f32>,
    /// ℓ_max: context budget t(prompt) + t(completion) in tokens [paper: 5000].
    #[arg(long, value_name = "TOKENS")]
    pub context: Option<usize>,
    /// Token cap of one completion [default: 512].
    #[arg(long, value_name = "TOKENS")]
    pub max_tokens: Option<usize>,
    /// No grammar-constrained decoding.
    #[arg(long)]
    pub no_grammar: bool,
    /// R: rounds in which checker or planner errors go back to the model [default: 0].
    #[arg(long, value_name = "R")]
    pub repair: Option<usize>,
    /// Do not read or write the completion cache.
    #[arg(long)]
    pub no_cache: bool,
    /// embedded: evaluate every prompt from scratch (no KV reuse of the shared prefix).
    #[arg(long)]
    pub no_prefix_reuse: bool,
    /// Let Z leave out facts the domain's invariants determine (a clear block, an empty
    /// hand); the demonstrations leave them out too, and the checker completes them.
    #[arg(long)]
    pub fewer_facts: bool,
    /// embedded: threads for llama.cpp [default: all cores].
    #[arg(long, value_name = "N")]
    pub llm_threads: Option<usize>,
}

/// The keys of the translation stage in a config file.
fn translate_keys() -> Vec<String> {
    match toml::Value::try_from(TranslateConfig::default()) {
        Ok(toml::Value::Table(t)) => t.keys().cloned().collect(),
        _ => Vec::new(),
    }
    .into_iter()
    // Optional keys are absent from the serialised default.
    .chain(
        [
            "model_path",
            "llm_url",
            "model",
            "api_key_env",
            "cache_path",
        ]
        .iter()
        .map(|s| s.to_string()),
    )
    .collect()
}

/// Splits a config file into the planner's TOML and the translation stage's TOML.
pub fn split_config(text: &str) -> Result<(String, String), String> {
    let table: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
    let keys = translate_keys();
    let (mut plan, mut translate) = (toml::Table::new(), toml::Table::new());
    for (k, v) in table {
        if keys.contains(&k) {
            translate.insert(k, v);
        } else {
            plan.insert(k, v);
        }
    }
    Ok((
        toml::to_string(&plan).map_err(|e| e.to_string())?,
        toml::to_string(&translate).map_err(|e| e.to_string())?,
    ))
}

/// The translation keys of the config file `path`, as TOML.
pub fn translate_section(path: &Path) -> Result<String, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let (_, t) = split_config(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(t)
}

/// The flags that choose or run the model, each with whether it takes a value. With
/// `solve --cluster` they are the coordinator's (`plahx cluster -- solve` moves them there).
pub const MODEL_FLAGS: [(&str, bool); 10] = [
    ("--llm", true),
    ("--model-path", true),
    ("--llm-url", true),
    ("--model", true),
    ("--api-key-env", true),
    ("--llm-timeout", true),
    ("--context", true),
    ("--llm-threads", true),
    ("--no-cache", false),
    ("--no-prefix-reuse", false),
];

impl LlmFlags {
    /// The [`MODEL_FLAGS`] given on this command line.
    pub fn model_flags_given(&self) -> Vec<&'static str> {
        let given = [
            self.llm.is_some(),
            self.model_path.is_some(),
            self.llm_url.is_some(),
            self.model.is_some(),
            self.api_key_env.is_some(),
            self.llm_timeout.is_some(),
            self.context.is_some(),
            self.llm_threads.is_some(),
            self.no_cache,
            self.no_prefix_reuse,
        ];
        MODEL_FLAGS
            .iter()
            .zip(given)
            .filter_map(|(&(flag, _), g)| g.then_some(flag))
            .collect()
    }

    /// The translation config: `file` (its translation keys), then these flags.
    pub fn config(&self, file: Option<&PathBuf>) -> Result<TranslateConfig, String> {
        let mut c = match file {
            Some(path) => toml::from_str::<TranslateConfig>(&translate_section(path)?)
                .map_err(|e| format!("{}: {e}", path.display()))?,
            None => TranslateConfig::default(),
        };
        if let Some(v) = self.llm {
            c.llm = v;
        }
        macro_rules! set {
            ($($flag:ident => $field:ident),*) => { $( if let Some(v) = &self.$flag { c.$field = v.clone().into(); } )* };
        }
        set!(model_path => model_path, llm_url => llm_url, model => model,
             api_key_env => api_key_env);
        macro_rules! set_copy {
            ($($flag:ident => $field:ident),*) => { $( if let Some(v) = self.$flag { c.$field = v; } )* };
        }
        set_copy!(llm_timeout => llm_timeout, shots => shots, temperature => temperature,
                  context => context, max_tokens => max_tokens, repair => repair,
                  llm_threads => threads);
        if self.no_grammar {
            c.grammar = false;
        }
        if self.no_cache {
            c.cache = false;
        }
        if self.no_prefix_reuse {
            c.prefix_reuse = false;
        }
        if self.fewer_facts {
            c.complete_facts = true;
        }
        if c.llm_url.is_some() && self.llm.is_none() && c.llm == BackendKind::Embedded {
            // --llm-url alone means a served model.
            c.llm = BackendKind::Openai;
        }
        c.check()?;
        Ok(c)
    }
}
