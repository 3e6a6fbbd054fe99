//! PLAHX's meta-heuristic planner: a population of small action subspaces, each searched by
//! A* + hFF under a shared bound f_global, evolved by union, compatibility-guided sampling and
//! mutation (the paper's "Phase 2: Planning Stage"; DESIGN.md maps every symbol to code).
//!
//! The modules, from the inside out:
//! - [`config`]: Table 5's parameters and this implementation's additions;
//! - [`guidance`]: the relaxed plan and landmarks of s_I;
//! - [`effort`]: the expansion budgets, fixed or scaled with the task;
//! - [`genome`]: the encoding x^(i), critical actions, and the global-search operators;
//! - [`seeding`]: the initial genomes, random or guided;
//! - [`growth`]: directed variation (subspaces grown on demand, plan recombination);
//! - [`widening`], [`rescue`]: what an island does when its subspaces hold no plan;
//! - [`conflicts`]: the conflict recorder w(a, a') and its penalty;
//! - [`local`]: the local A* in a subspace and the conflict observation;
//! - [`memo`]: subspaces already searched;
//! - [`signal`]: what an island receives ([`InputSignal`]) and sends ([`OutputSignal`]);
//! - [`island`]: a sub-population that runs one generation at a time, serialisable;
//! - [`topology`], [`migration`]: where migrants go, which are sent, which they replace, and
//!   the log of their journeys;
//! - [`archipelago`]: the coordinator's view of the islands (in-process implementation here,
//!   the cluster's in `plahx-coordinator`);
//! - [`driver`]: archive Π*, f_global, termination, fallback and polishing over any
//!   archipelago;
//! - [`report`]: what a run returns;
//! - [`error`]: the typed errors.

pub mod archipelago;
pub mod config;
pub mod conflicts;
pub mod driver;
pub mod effort;
pub mod error;
pub mod generation;
pub mod genome;
pub mod growth;
pub mod guidance;
pub mod island;
pub mod local;
pub mod memo;
pub mod migration;
pub mod report;
pub mod rescue;
pub mod seeding;
pub mod signal;
pub mod topology;
pub mod widening;
pub mod workspace;

pub use archipelago::{evolve_islands, island_sizes, Archipelago, LocalArchipelago};
pub use config::{
    BoundSharing, ConflictMode, Effort, FallbackSearch, LocalAlgorithm, LocalSearch, PlahxConfig,
    Seeding, SubspaceLimit, Variation,
};
pub use conflicts::{ConflictEvent, ConflictRecorder};
pub use driver::{run, Driver, RunObserver};
pub use effort::Budgets;
pub use error::{ErrorClass, PlahxError};
pub use generation::{OpenGeneration, SearchJob, SearchOutcome};
pub use genome::{weighted_sample, ActionSpace};
pub use growth::{around_plan, grown, missing_actions, plan_genome, plan_neighbourhood};
pub use guidance::{relaxed_plan, relaxed_plan_into, Guidance, RelaxedPlanMarks};
pub use island::{needs_guidance, Island, IslandContext, Member};
pub use local::{local_search, search_conflicts, Fitness, LocalLimits, LocalResult};
pub use memo::{subspace_key, Memo, MemoEntry};
pub use migration::{
    fair_replace, genome_hash, select_best, MigrationMode, MigrationRecord, Router,
};
pub use report::{
    process_cpu_seconds, ArchivedPlan, BoundPoint, PlahxReport, PlanSource, RunLimits, StopReason,
};
pub use rescue::{greedy_probe, rescues};
pub use seeding::{initial_genome, seed_kind, SeedKind};
pub use signal::{
    GenerationStats, GenerationStep, InputSignal, IslandId, IslandReport, Mailbox, Migrant,
    OutputSignal,
};
pub use topology::Topology;
pub use widening::{Widening, PATIENCE, WIDENING_STEPS};
pub use workspace::LocalWorkspace;

#[cfg(test)]
mod tests;
