//! PLAHX's meta-heuristic planner: a population of small action subspaces, each searched by
//! A* + hFF under a shared bound f_global, evolved by union, compatibility-guided sampling and
//! mutation (the paper's "Phase 2: Planning Stage"; DESIGN.md maps every symbol to code).
//!
//! - [`config`]: Table 5's parameters and this implementation's additions;
//! - [`genome`]: the encoding x^(i), critical actions, and the global-search operators;
//! - [`conflicts`]: the conflict recorder w(a, a') and its penalty;
//! - [`local`]: the local A* in a subspace and the conflict observation;
//! - [`island`]: a sub-population evolving one generation at a time;
//! - [`exchange`]: the signals between islands and the link they travel through;
//! - [`run`]: the in-process coordinator (archive, f_global, termination, fallback).

pub mod config;
pub mod conflicts;
pub mod exchange;
pub mod genome;
pub mod island;
pub mod local;
pub mod run;

pub use config::{BoundSharing, ConflictMode, PlahxConfig, SubspaceLimit};
pub use conflicts::{ConflictEvent, ConflictRecorder};
pub use exchange::{InProcessHub, IslandId, IslandLink, Migrant, Signal};
pub use genome::{weighted_sample, ActionSpace};
pub use island::{Island, Member};
pub use local::{local_search, search_conflicts, Fitness, LocalResult};
pub use run::{
    process_cpu_seconds, run, ArchivedPlan, BoundPoint, PlahxReport, PlanSource, RunLimits,
    StopReason,
};

#[cfg(test)]
mod tests;
