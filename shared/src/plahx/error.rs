//! The errors of the population search, typed so that each caller can map them: the command
//! line to exit codes, the cluster daemons to gRPC status codes.

use super::signal::IslandId;

/// Everything that can stop a PLAHX run before it produces a report.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlahxError {
    /// A configuration value the method cannot run with.
    #[error("invalid `{field}`: {reason}")]
    InvalidConfig { field: &'static str, reason: String },
    /// A configuration file that is not valid TOML, or has unknown keys.
    #[error("{0}")]
    ConfigSyntax(String),
    /// The worker thread pool could not be started.
    #[error("cannot start {threads} threads: {reason}")]
    ThreadPool { threads: usize, reason: String },
    /// An island snapshot that does not decode, or does not fit the task.
    #[error("island snapshot: {0}")]
    Snapshot(String),
    /// A message for an island this archipelago does not hold, or a report missing.
    #[error("island {island}: {reason}")]
    Island { island: IslandId, reason: String },
    /// The transport between the coordinator and its workers failed (cluster archipelagos).
    #[error("transport: {0}")]
    Transport(String),
}

/// How a caller should classify an error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorClass {
    /// The input (configuration, snapshot, message) is wrong: the user or peer must fix it.
    Input,
    /// The machine or the network failed; retrying may help.
    Resource,
    /// A broken invariant between components.
    Internal,
}

impl PlahxError {
    pub(crate) fn config(field: &'static str, reason: impl Into<String>) -> PlahxError {
        PlahxError::InvalidConfig {
            field,
            reason: reason.into(),
        }
    }

    /// The class of this error.
    ///
    /// ```
    /// use plahx_core::plahx::{ErrorClass, PlahxConfig};
    /// let bad = PlahxConfig { population: 0, ..PlahxConfig::default() };
    /// assert_eq!(bad.check().unwrap_err().class(), ErrorClass::Input);
    /// ```
    pub fn class(&self) -> ErrorClass {
        match self {
            PlahxError::InvalidConfig { .. }
            | PlahxError::ConfigSyntax(_)
            | PlahxError::Snapshot(_) => ErrorClass::Input,
            PlahxError::ThreadPool { .. } | PlahxError::Transport(_) => ErrorClass::Resource,
            PlahxError::Island { .. } => ErrorClass::Internal,
        }
    }
}
