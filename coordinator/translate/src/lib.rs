//! The PLAHX translation stage (the paper's "Phase 1"): a task in natural language becomes the
//! minimal abstraction Z = ⟨O, s_I, s_G⟩ of a predefined PDDL domain, written by a language
//! model and checked by `plahx_core::abstraction::check`.
//!
//! ```no_run
//! use plahx_translate::{TargetDomain, TranslateConfig, Translator};
//! let translator = Translator::new(TranslateConfig::default())?; // embedded SmolLM2
//! let domain = TargetDomain::builtin(plahx_domains::Domain::Blocks);
//! let t = translator.translate(&domain, "[Goal] Stack 2 red blocks.\n[Initial State] …")?;
//! match (&t.z, &t.failure) {
//!     (Some(z), _) => println!("{z}"),
//!     (_, Some(f)) => println!("{f}"), // syntax error at completion:1:17, context overflow, …
//!     _ => unreachable!(),
//! }
//! # Ok::<(), plahx_translate::TranslateError>(())
//! ```
//!
//! Modules, each with one purpose:
//! - [`config`]: [`TranslateConfig`], every setting (TOML keys = flags);
//! - [`target`]: [`TargetDomain`], the domain translated into;
//! - [`demos`]: the train split of demonstrations (u_i, z_i);
//! - [`prompt`]: 𝒫 = [u₁, z₁, …, u_k, z_k, u_query] as chat messages;
//! - [`grammar`]: the GBNF grammar of Z generated from the domain;
//! - [`backend`]: the [`backend::Llm`] trait and its embedded / openai / oracle implementations;
//! - [`cache`]: the SQLite completion cache;
//! - [`models`]: fetching and locating GGUF files;
//! - [`extract`]: reading Z (or PDDL) out of untrusted output with positions kept;
//! - [`translator`]: [`Translator`], the budgeted, cached, repairing translation loop;
//! - [`judge`]: equivalence up to renaming and the outcome classes against a ground truth;
//! - [`solve`]: text → plan in one process, behind the [`solve::PlanStage`] seam;
//! - [`baselines`]: the paper's LLM-P-FD / LLM-P-FF / ISR-LLM translations and domain drift;
//! - [`facts`]: completing the facts the domain's invariants determine (fewer facts to write).

pub mod backend;
pub mod baselines;
pub mod cache;
pub mod config;
pub mod demos;
pub mod error;
pub mod extract;
pub mod facts;
pub mod grammar;
pub mod judge;
pub mod models;
pub mod prompt;
pub mod solve;
pub mod target;
pub mod translator;

pub use config::{BackendKind, TranslateConfig};
pub use error::{Failure, OutcomeClass, TranslateError};
pub use target::TargetDomain;
pub use translator::{Attempt, TranslateRequest, Translation, Translator};
