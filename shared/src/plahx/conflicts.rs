//! The conflict recorder: pairwise action compatibility w(a, a'), the paper's Eq. (penalty).
//!
//! Every pair starts at w = 1 and is not stored; only pairs that conflicted are kept, in a
//! hash map (pair → weight, conflict count ε) and in a per-action partner list, so that
//! ω(a) = Σ_{a'∈C∖{a}} w(a, a') costs O(|conflicts of a|) instead of O(|C|):
//! ω(a) = |C∖{a}| − Σ_{a' ∈ C, conflicted with a} (1 − w(a, a')).
//!
//! On a conflict: w ← max(w − ρ·τ/(τ − ε), ℓ_b), where ε is the pair's count *before* this
//! conflict (so the first penalty is exactly ρ). The formula is undefined at ε = τ and
//! rewards conflicts beyond it, so from ε ≥ τ on the weight is pinned at ℓ_b.
//! The relation is symmetric: w(a, a') = w(a', a).

use rustc_hash::FxHashMap;
use serde::{Deserialize, Serialize};

/// One observed conflict between two actions (global indices, `first < second`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct ConflictEvent {
    pub first: u32,
    pub second: u32,
}

impl ConflictEvent {
    /// The unordered pair; `None` for an action paired with itself.
    pub fn new(a: u32, b: u32) -> Option<ConflictEvent> {
        match a.cmp(&b) {
            std::cmp::Ordering::Less => Some(ConflictEvent {
                first: a,
                second: b,
            }),
            std::cmp::Ordering::Greater => Some(ConflictEvent {
                first: b,
                second: a,
            }),
            std::cmp::Ordering::Equal => None,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct PairState {
    weight: f64,
    count: u32,
}

/// w(a, a') for all pairs of ground actions, sparse.
///
/// It serialises as the list of conflicted pairs in ascending order (the partner lists are
/// rebuilt), so a snapshot is deterministic and independent of hash order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(into = "RecorderSnapshot", try_from = "RecorderSnapshot")]
pub struct ConflictRecorder {
    pairs: FxHashMap<(u32, u32), PairState>,
    partners: Vec<Vec<u32>>,
    tau: f64,
    floor: f64,
}

impl ConflictRecorder {
    /// A recorder for `actions` ground actions with τ and ℓ_b.
    pub fn new(actions: usize, tau: f64, floor: f64) -> ConflictRecorder {
        ConflictRecorder {
            pairs: FxHashMap::default(),
            partners: vec![Vec::new(); actions],
            tau,
            floor,
        }
    }

    /// w(a, b); 1 for pairs that never conflicted.
    pub fn weight(&self, a: u32, b: u32) -> f64 {
        match ConflictEvent::new(a, b) {
            Some(e) => self
                .pairs
                .get(&(e.first, e.second))
                .map_or(1.0, |p| p.weight),
            None => 1.0,
        }
    }

    /// ε(a, b): how often the pair conflicted.
    pub fn count(&self, a: u32, b: u32) -> u32 {
        ConflictEvent::new(a, b)
            .and_then(|e| self.pairs.get(&(e.first, e.second)))
            .map_or(0, |p| p.count)
    }

    /// Applies one conflict with penalty magnitude ρ.
    ///
    /// ```
    /// use plahx_core::plahx::{ConflictEvent, ConflictRecorder};
    /// let mut r = ConflictRecorder::new(4, 200.0, 0.1);
    /// let e = ConflictEvent::new(3, 1).unwrap();
    /// r.penalize(e, 0.1);                       // ε = 0: w = 1 − 0.1·200/200
    /// assert!((r.weight(1, 3) - 0.9).abs() < 1e-12);
    /// r.penalize(e, 0.1);                       // ε = 1: w = 0.9 − 0.1·200/199
    /// assert!((r.weight(3, 1) - (0.9 - 20.0 / 199.0)).abs() < 1e-12);
    /// for _ in 0..20 { r.penalize(e, 0.1); }
    /// assert_eq!(r.weight(1, 3), 0.1);           // never below ℓ_b
    /// ```
    pub fn penalize(&mut self, e: ConflictEvent, rho: f64) {
        let key = (e.first, e.second);
        let entry = self.pairs.entry(key).or_insert_with(|| {
            insert_sorted(&mut self.partners[e.first as usize], e.second);
            insert_sorted(&mut self.partners[e.second as usize], e.first);
            PairState {
                weight: 1.0,
                count: 0,
            }
        });
        let eps = entry.count as f64;
        entry.weight = if eps >= self.tau {
            self.floor
        } else {
            (entry.weight - rho * self.tau / (self.tau - eps)).max(self.floor)
        };
        entry.count += 1;
    }

    /// ω(a) within a set C given as a membership test and its size:
    /// Σ_{a' ∈ C∖{a}} w(a, a').
    pub fn omega(&self, a: u32, in_c: impl Fn(u32) -> bool, c_len: usize) -> f64 {
        let others = if in_c(a) { c_len - 1 } else { c_len } as f64;
        let deficit: f64 = self.partners[a as usize]
            .iter()
            .filter(|&&b| in_c(b))
            .map(|&b| 1.0 - self.weight(a, b))
            .sum();
        (others - deficit).max(0.0)
    }

    /// Number of pairs that ever conflicted.
    pub fn conflicted_pairs(&self) -> usize {
        self.pairs.len()
    }
}

/// Partner lists stay ascending, so ω sums its terms in one order however the recorder was
/// built (live, or restored from a snapshot): floating-point results stay bit-identical.
fn insert_sorted(list: &mut Vec<u32>, x: u32) {
    if let Err(at) = list.binary_search(&x) {
        list.insert(at, x);
    }
}

/// The serialised form of a [`ConflictRecorder`].
#[derive(Clone, Debug, Serialize, Deserialize)]
struct RecorderSnapshot {
    actions: u32,
    tau: f64,
    floor: f64,
    /// (first, second, weight, count), ascending by pair.
    pairs: Vec<(u32, u32, f64, u32)>,
}

impl From<ConflictRecorder> for RecorderSnapshot {
    fn from(r: ConflictRecorder) -> RecorderSnapshot {
        let mut pairs: Vec<(u32, u32, f64, u32)> = r
            .pairs
            .iter()
            .map(|(&(a, b), p)| (a, b, p.weight, p.count))
            .collect();
        pairs.sort_unstable_by_key(|&(a, b, _, _)| (a, b));
        RecorderSnapshot {
            actions: r.partners.len() as u32,
            tau: r.tau,
            floor: r.floor,
            pairs,
        }
    }
}

impl TryFrom<RecorderSnapshot> for ConflictRecorder {
    type Error = String;
    fn try_from(s: RecorderSnapshot) -> Result<ConflictRecorder, String> {
        let mut r = ConflictRecorder::new(s.actions as usize, s.tau, s.floor);
        for (a, b, weight, count) in s.pairs {
            if a >= b || b >= s.actions {
                return Err(format!(
                    "conflict pair ({a}, {b}) is not an ordered pair of the {} actions",
                    s.actions
                ));
            }
            insert_sorted(&mut r.partners[a as usize], b);
            insert_sorted(&mut r.partners[b as usize], a);
            r.pairs.insert((a, b), PairState { weight, count });
        }
        Ok(r)
    }
}
