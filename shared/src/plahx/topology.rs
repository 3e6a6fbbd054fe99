//! The migration topology: which islands an island's emigrants may go to (pagmo2's
//! `topology`). A directed graph over the global island ids 0..K.

use super::error::PlahxError;
use super::signal::IslandId;
use serde::{Deserialize, Serialize};

/// The graph migrants travel along. In TOML: `topology = "ring"`, `topology = "full"`, or
/// `topology = { edges = [[0, 1], [1, 0]] }`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Topology {
    /// i → i + 1 (mod K): the classic island ring.
    #[default]
    Ring,
    /// Every island to every other.
    Full,
    /// A free-form list of directed edges (source, destination).
    Edges(Vec<(IslandId, IslandId)>),
}

impl Topology {
    /// The out-neighbours of `from` among `islands` islands, ascending.
    ///
    /// ```
    /// use plahx_core::plahx::Topology;
    /// assert_eq!(Topology::Ring.neighbours(3, 4), vec![0]);
    /// assert_eq!(Topology::Full.neighbours(1, 3), vec![0, 2]);
    /// assert_eq!(Topology::Edges(vec![(0, 2), (0, 1), (1, 0)]).neighbours(0, 3), vec![1, 2]);
    /// assert!(Topology::Ring.neighbours(0, 1).is_empty());
    /// ```
    pub fn neighbours(&self, from: IslandId, islands: u32) -> Vec<IslandId> {
        if islands < 2 || from >= islands {
            return Vec::new();
        }
        match self {
            Topology::Ring => vec![(from + 1) % islands],
            Topology::Full => (0..islands).filter(|&i| i != from).collect(),
            Topology::Edges(edges) => {
                let mut out: Vec<IslandId> = edges
                    .iter()
                    .filter(|&&(s, d)| s == from && d < islands && d != from)
                    .map(|&(_, d)| d)
                    .collect();
                out.sort_unstable();
                out.dedup();
                out
            }
        }
    }

    /// Rejects edges that name islands outside 0..K or loop on one island.
    pub fn check(&self, islands: u32) -> Result<(), PlahxError> {
        if let Topology::Edges(edges) = self {
            if let Some(&(s, d)) = edges
                .iter()
                .find(|&&(s, d)| s >= islands || d >= islands || s == d)
            {
                return Err(PlahxError::config(
                    "topology",
                    format!("edge ({s}, {d}) is not an edge between two of the {islands} islands"),
                ));
            }
        }
        Ok(())
    }
}
