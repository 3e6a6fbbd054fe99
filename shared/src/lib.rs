//! The PLAHX planning core.
//!
//! Layers, each a module with one purpose:
//! - [`abstraction`]: the minimal abstraction Z = ⟨objects, init, goal⟩ and its embedding;
//! - [`pddl`]: parse and check PDDL into a lifted model with source-located errors;
//! - [`ground`]: instantiate the lifted model into a [`ground::GroundTask`] (facts and actions
//!   by index), keeping only what is relaxed-reachable, relevant and not ruled out by mutex
//!   groups (lifted invariant synthesis);
//! - [`search`]: packed states, the state registry, successor generation, A* and GBFS;
//! - [`heuristic`]: hFF, hadd, hmax, LM-cut and goal count over the delete relaxation;
//! - [`validate`]: plan checking against the *lifted* model, independent of grounding;
//! - [`plahx`]: the PLAHX population search over action subspaces;
//! - [`plan`]: reading and writing plans in the IPC format;
//! - [`planner`]: one entry point that grounds, searches and validates.

pub mod abstraction;
pub mod ground;
pub mod heuristic;
pub mod pddl;
pub mod plahx;
pub mod plan;
pub mod planner;
pub mod search;
pub mod validate;

#[cfg(test)]
mod test_fixtures;
