//! Two kinds of failure, kept apart on purpose.
//!
//! - [`TranslateError`]: the translation could not be *attempted* — a bad setting, an empty
//!   task text, a missing model file, an unreachable server. Returned as `Err`.
//! - [`OutcomeClass`]: the model answered and its answer failed — the paper's Fig. 2 classes.
//!   Model output is untrusted input, so these are results (`Ok(Translation)` with a class),
//!   never panics or `Err`s.

use plahx_core::pddl::Diagnostic;
use serde::{Deserialize, Serialize};

/// Why a translation could not be attempted.
#[derive(Debug, thiserror::Error)]
pub enum TranslateError {
    /// A setting or argument no run can use.
    #[error("{0}")]
    Config(String),
    /// The task text is empty or cannot be a task.
    #[error("task text: {0}")]
    BadTask(String),
    /// The domain file does not check.
    #[error("domain: {0}")]
    Domain(Diagnostic),
    /// The model file is missing or unreadable, or could not be fetched.
    #[error("model: {0}")]
    Model(String),
    /// The backend failed for reasons other than its output (transport, HTTP status, load).
    #[error("{backend} backend: {message}")]
    Backend {
        /// `embedded`, `openai` or `oracle`.
        backend: String,
        /// What went wrong (never contains an API key).
        message: String,
    },
    /// The completion cache could not be opened or written.
    #[error("completion cache: {0}")]
    Cache(String),
    /// Interrupted (Ctrl-C).
    #[error("interrupted")]
    Cancelled,
}

/// The outcome classes of the paper's Fig. 2.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutcomeClass {
    /// The output is not a valid Z (or problem, or domain) for the domain: it does not parse,
    /// names unknown predicates, objects or types, has a wrong arity, or was cut off by the
    /// token or wall-clock cap.
    SyntaxError,
    /// The output checks but is not the task: not equivalent to the ground truth, and its plan
    /// (if any) does not solve the ground-truth problem.
    SemanticError,
    /// The translation is right (equivalent to the ground truth) or unjudged, but no valid
    /// plan came out of the planner.
    PlanInvalid,
    /// A plan that the validator accepts on the ground-truth problem (without a ground truth:
    /// on the translated problem).
    Success,
    /// t(𝒫) + t(C(𝒫)) > ℓ_max.
    ContextOverflow,
    /// The generated domain drifted from the predefined one: Drift(Θ, Θ′) > τ_d.
    DomainDrift,
}

impl OutcomeClass {
    /// All six, in the order of the paper's figure caption.
    pub const ALL: [OutcomeClass; 6] = [
        OutcomeClass::SyntaxError,
        OutcomeClass::SemanticError,
        OutcomeClass::PlanInvalid,
        OutcomeClass::Success,
        OutcomeClass::ContextOverflow,
        OutcomeClass::DomainDrift,
    ];

    /// The snake_case name used in JSON and tables.
    pub fn name(self) -> &'static str {
        match self {
            OutcomeClass::SyntaxError => "syntax_error",
            OutcomeClass::SemanticError => "semantic_error",
            OutcomeClass::PlanInvalid => "plan_invalid",
            OutcomeClass::Success => "success",
            OutcomeClass::ContextOverflow => "context_overflow",
            OutcomeClass::DomainDrift => "domain_drift",
        }
    }
}

impl std::fmt::Display for OutcomeClass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A failed attempt: its class, a message and, where the output is at fault, the position in
/// the model's completion (`completion:LINE:COL`).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Failure {
    /// The class.
    pub class: OutcomeClass,
    /// What was wrong, in one line.
    pub message: String,
    /// `completion:LINE:COL`, when the failure has a place in the output.
    pub position: Option<String>,
    /// The full diagnostic with the offending line underlined, when there is one.
    pub diagnostic: Option<String>,
}

impl Failure {
    /// A failure without a position.
    pub fn new(class: OutcomeClass, message: impl Into<String>) -> Failure {
        Failure {
            class,
            message: message.into(),
            position: None,
            diagnostic: None,
        }
    }

    /// A failure located by a diagnostic.
    pub fn at(class: OutcomeClass, d: &Diagnostic) -> Failure {
        let position = d.position();
        Failure {
            class,
            message: d.message.clone(),
            position: (!position.is_empty()).then_some(position),
            diagnostic: Some(d.to_string()),
        }
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.position {
            Some(p) => write!(f, "{}: {p}: {}", self.class, self.message),
            None => write!(f, "{}: {}", self.class, self.message),
        }
    }
}
