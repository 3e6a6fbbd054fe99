//! The memo of searched subspaces: a subspace already searched under a bound at least as
//! high is not searched again (the answer could only be the same or worse).
//!
//! Each island owns its memo, and a generation reads only what earlier generations wrote, so
//! an island's run does not depend on which process or thread evaluates which member.

use super::local::Fitness;
use rustc_hash::{FxHashMap, FxHasher};
use serde::{Deserialize, Serialize};
use std::hash::{Hash, Hasher};

/// A subspace's identity (a hash of its ascending action list).
pub fn subspace_key(subspace: &[u32]) -> u64 {
    let mut h = FxHasher::default();
    subspace.hash(&mut h);
    h.finish()
}

/// What a search of one subspace found, and under which bound.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MemoEntry {
    pub bound: u32,
    pub fitness: Fitness,
    /// The actions the search found missing (directed variation; empty otherwise).
    #[serde(default)]
    pub wanted: Vec<u32>,
}

/// Subspace key → the last search of that subspace. Serialises as an ascending list.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(into = "Vec<(u64, MemoEntry)>", from = "Vec<(u64, MemoEntry)>")]
pub struct Memo(FxHashMap<u64, MemoEntry>);

impl Memo {
    /// The remembered fitness if the subspace was searched under a bound ≥ `bound`.
    ///
    /// ```
    /// use plahx_core::plahx::{Fitness, Memo, MemoEntry};
    /// let mut memo = Memo::default();
    /// memo.insert(7, MemoEntry { bound: 20, fitness: Fitness::UNKNOWN, wanted: vec![] });
    /// assert!(memo.answer(7, 15).is_some()); // a lower bound can only find less
    /// assert!(memo.answer(7, 25).is_none());
    /// ```
    pub fn answer(&self, key: u64, bound: u32) -> Option<Fitness> {
        self.0
            .get(&key)
            .filter(|e| bound <= e.bound)
            .map(|e| e.fitness)
    }

    /// The wanted actions of the last search of the subspace (empty if none or unknown).
    pub fn wanted(&self, key: u64) -> &[u32] {
        self.0.get(&key).map_or(&[], |e| e.wanted.as_slice())
    }

    pub fn insert(&mut self, key: u64, entry: MemoEntry) {
        self.0.insert(key, entry);
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl From<Memo> for Vec<(u64, MemoEntry)> {
    fn from(m: Memo) -> Self {
        let mut v: Vec<(u64, MemoEntry)> = m.0.into_iter().collect();
        v.sort_unstable_by_key(|&(k, _)| k);
        v
    }
}

impl From<Vec<(u64, MemoEntry)>> for Memo {
    fn from(v: Vec<(u64, MemoEntry)>) -> Self {
        Memo(v.into_iter().collect())
    }
}
