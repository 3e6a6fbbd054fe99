//! What an island receives and what it sends: one enum per direction, as aries separates
//! `InputSignal` from `OutputSignal`.
//!
//! Islands never touch each other's state. In each generation an island gets the
//! [`InputSignal`]s routed to it since its previous generation and returns an
//! [`IslandReport`] holding its [`OutputSignal`]s. Who routes them is the archipelago's
//! business ([`super::migration::Router`] decides the destinations): the same island code runs
//! in one process or in a worker of the cluster. Island ids are global across the whole run,
//! never indices into one process's vector.

use super::conflicts::ConflictEvent;
use super::local::Fitness;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Duration;

/// A global island id: islands 0..K of a run, wherever they live.
pub type IslandId = u32;

/// An individual sent to another island.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Migrant {
    pub genome: Vec<u32>,
    pub fitness: Fitness,
}

/// A message addressed to an island.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum InputSignal {
    /// Individuals of island `from`, chosen by its selection policy.
    Migrants {
        from: IslandId,
        generation: u32,
        migrants: Vec<Migrant>,
    },
    /// Conflicts island `from` observed in one generation, to apply with this island's ρ(m).
    ConflictDeltas {
        from: IslandId,
        generation: u32,
        events: Vec<ConflictEvent>,
    },
    /// f_global was lowered to `value` (read at once by searches under immediate bound
    /// sharing; in lockstep the bound of a generation is fixed by its step).
    Bound { value: u32 },
    /// The run ends: the island skips its remaining local searches.
    Stop,
}

/// A message an island sends; the archipelago routes it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum OutputSignal {
    /// A plan found by a local search (global action indices), for the archive. The
    /// coordinator re-validates it before archiving: an island is never trusted.
    PlanFound {
        individual: u32,
        generation: u32,
        cost: u32,
        plan: Vec<u32>,
    },
    /// Emigrants chosen by the selection policy, for the topology to deliver.
    Migrants {
        generation: u32,
        migrants: Vec<Migrant>,
    },
    /// Conflicts observed in this generation, for every other island.
    ConflictDeltas {
        generation: u32,
        events: Vec<ConflictEvent>,
    },
}

/// What starts generation m on every island.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct GenerationStep {
    /// m, counted from 1.
    pub generation: u32,
    /// f_global when the generation starts (`u32::MAX`: no plan yet).
    pub bound: u32,
    /// Wall-clock time left in the run; local searches stop when it is spent.
    pub time_left: Option<Duration>,
}

/// The messages for each island in one generation, by island id (ordered, so that every
/// archipelago delivers them in the same order).
pub type Mailbox = BTreeMap<IslandId, Vec<InputSignal>>;

/// Counters of one island's generation; the driver sums them into the run's report.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GenerationStats {
    /// Local searches run (one per distinct subspace not answered by the memo).
    pub searched: u32,
    /// Members answered by the memo, or sharing a subspace searched in this generation.
    pub memoised: u32,
    /// Members not evaluated because the run was stopping (time, Ctrl-C, `Stop`).
    pub skipped: u32,
    pub genome_len_sum: u64,
    pub genome_len_max: u32,
    pub subspace_sum: u64,
    pub subspace_max: u32,
    /// Σ |Ā^(i)| over the searches run.
    pub effective_sum: u64,
    pub expanded: u64,
    pub generated: u64,
    pub evaluated: u64,
    /// Conflict events observed by this island's searches.
    pub conflicts: u32,
    /// Pairs in the island's conflict recorder after the generation.
    pub conflicted_pairs: u32,
    /// The island's width after the generation (`widening.rs`); the widest of several.
    pub widening: u32,
}

impl GenerationStats {
    /// Adds another island's (or generation's) counters; maxima stay maxima.
    pub fn absorb(&mut self, o: &GenerationStats) {
        self.searched += o.searched;
        self.memoised += o.memoised;
        self.skipped += o.skipped;
        self.genome_len_sum += o.genome_len_sum;
        self.genome_len_max = self.genome_len_max.max(o.genome_len_max);
        self.subspace_sum += o.subspace_sum;
        self.subspace_max = self.subspace_max.max(o.subspace_max);
        self.effective_sum += o.effective_sum;
        self.expanded += o.expanded;
        self.generated += o.generated;
        self.evaluated += o.evaluated;
        self.conflicts += o.conflicts;
        self.conflicted_pairs = self.conflicted_pairs.max(o.conflicted_pairs);
        self.widening = self.widening.max(o.widening);
    }
}

/// One island's answer to a [`GenerationStep`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IslandReport {
    pub island: IslandId,
    pub generation: u32,
    pub outputs: Vec<OutputSignal>,
    pub stats: GenerationStats,
}
