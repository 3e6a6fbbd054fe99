//! h² reachability on the ground task: which pairs of facts can hold together, and the actions
//! and facts that needs rule out.
//!
//! h² (Haslum & Geffner 2000, "Admissible heuristics for optimal planning") computes, as a
//! fixpoint from the initial state, the pairs of facts that may be true together: an action
//! whose precondition is pairwise reachable makes every pair of its adds reachable, and every
//! pair of an add with a fact it neither adds nor deletes that is pairwise reachable with all
//! of its preconditions. A pair never reached is mutex in every reachable state, so an action
//! needing it never applies. It finds mutexes that the invariants ([`super::invariants`]) do
//! not, relations rather than groups (depot: a crate on a pallet is at the pallet's place), and
//! costs O(|F|²) memory and O(|A|·|F|) time per sweep, which is why by default it runs on
//! small and medium tasks only ([`super::H2Mode::Auto`]).
//!
//! Pairs are a symmetric bit matrix, one row per fact; the diagonal is single-fact
//! reachability. An action is revisited only when a row of one of its preconditions grew since
//! its last visit (the mask it contributes can only grow with those rows). Negative
//! preconditions are ignored, which only makes more pairs reachable: still sound.

use super::GroundTask;

/// What [`prune_h2`] removed.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct H2Pruned {
    pub actions: usize,
    pub facts: usize,
}

struct Pairs {
    words: usize,
    bits: Vec<u64>,
    /// Per fact: how often its row grew (an action's inputs changed when a sum changes).
    version: Vec<u64>,
    /// The facts reached at all (the row of an empty precondition), and its version.
    singles: Vec<u64>,
    singles_version: u64,
}

impl Pairs {
    fn row(&self, f: u32) -> &[u64] {
        &self.bits[f as usize * self.words..(f as usize + 1) * self.words]
    }

    fn has(&self, p: u32, q: u32) -> bool {
        self.row(p)[q as usize / 64] >> (q % 64) & 1 == 1
    }

    fn set(&mut self, p: u32, q: u32) -> bool {
        let w = p as usize * self.words + q as usize / 64;
        let bit = 1u64 << (q % 64);
        if self.bits[w] & bit != 0 {
            return false;
        }
        self.bits[w] |= bit;
        self.version[p as usize] += 1;
        true
    }

    fn set_pair(&mut self, p: u32, q: u32) -> bool {
        let a = self.set(p, q);
        let b = self.set(q, p);
        a || b
    }

    /// Whether every pair of `facts` (each fact with itself included) is reachable.
    fn all_pairs(&self, facts: &[u32]) -> bool {
        facts
            .iter()
            .enumerate()
            .all(|(i, &p)| facts[i..].iter().all(|&q| self.has(p, q)))
    }
}

/// Runs h² and removes the actions it proves inapplicable and the facts it proves unreachable;
/// sets `task.unsolvable` when two goal facts are h²-mutex.
pub(super) fn prune_h2(task: &mut GroundTask) -> H2Pruned {
    let pairs = reachable_pairs(task);
    if let Some((p, q)) = unreachable_pair(&pairs, &task.goal) {
        task.unsolvable.get_or_insert(if p == q {
            format!("goal {} is unreachable (h²)", task.facts[p as usize])
        } else {
            format!(
                "the goal facts {} and {} are mutex (h²): no reachable state has both",
                task.facts[p as usize], task.facts[q as usize]
            )
        });
        return H2Pruned::default();
    }
    let reached: Vec<bool> = (0..task.facts.len() as u32)
        .map(|f| pairs.has(f, f))
        .collect();
    let before = task.actions.len();
    task.actions.retain(|a| pairs.all_pairs(&a.pre));
    let pruned = H2Pruned {
        actions: before - task.actions.len(),
        facts: reached.iter().filter(|r| !**r).count(),
    };
    super::retain_facts(task, &reached);
    pruned
}

/// Two facts of `facts` (possibly one fact twice) that h² never reaches together.
fn unreachable_pair(pairs: &Pairs, facts: &[u32]) -> Option<(u32, u32)> {
    facts.iter().enumerate().find_map(|(i, &p)| {
        facts[i..]
            .iter()
            .find(|&&q| !pairs.has(p, q))
            .map(|&q| (p, q))
    })
}

/// The h² fixpoint from the initial state (see the module header).
fn reachable_pairs(task: &GroundTask) -> Pairs {
    let n = task.facts.len();
    let words = n.div_ceil(64).max(1);
    let mut pairs = Pairs {
        words,
        bits: vec![0; n * words],
        version: vec![0; n],
        singles: vec![0; words],
        singles_version: 0,
    };
    for &p in &task.init {
        pairs.reach(p);
        for &q in &task.init {
            pairs.set(p, q);
        }
    }
    let mut seen = vec![u64::MAX; task.actions.len()];
    let mut scratch = Scratch {
        mask: vec![0; words],
        fresh: Vec::new(),
    };
    loop {
        let mut changed = false;
        for (ai, a) in task.actions.iter().enumerate() {
            let inputs: u64 = if a.pre.is_empty() {
                pairs.singles_version
            } else {
                a.pre.iter().map(|&r| pairs.version[r as usize]).sum()
            };
            if seen[ai] == inputs || !pairs.all_pairs(&a.pre) {
                continue;
            }
            seen[ai] = inputs;
            changed |= pairs.apply(a, &mut scratch);
        }
        if !changed {
            return pairs;
        }
    }
}

/// Buffers [`Pairs::apply`] reuses.
struct Scratch {
    mask: Vec<u64>,
    fresh: Vec<u32>,
}

impl Pairs {
    fn reach(&mut self, p: u32) {
        let (w, bit) = (p as usize / 64, 1u64 << (p % 64));
        if self.singles[w] & bit == 0 {
            self.singles[w] |= bit;
            self.singles_version += 1;
        }
    }

    /// Adds the pairs an applicable action makes reachable; whether any was new.
    fn apply(&mut self, a: &super::GroundAction, scratch: &mut Scratch) -> bool {
        let mut changed = false;
        for (i, &p) in a.add.iter().enumerate() {
            self.reach(p);
            for &q in &a.add[i..] {
                changed |= self.set_pair(p, q);
            }
        }
        // Facts that may hold beside all preconditions and that the action leaves alone.
        let mask = &mut scratch.mask;
        match a.pre.split_first() {
            None => mask.copy_from_slice(&self.singles),
            Some((&first, rest)) => {
                mask.copy_from_slice(self.row(first));
                for &r in rest {
                    for (m, &x) in mask.iter_mut().zip(self.row(r)) {
                        *m &= x;
                    }
                }
            }
        }
        for &f in a.del.iter().chain(&a.add) {
            mask[f as usize / 64] &= !(1 << (f % 64));
        }
        for &p in &a.add {
            scratch.fresh.clear();
            for (w, (&m, &x)) in scratch.mask.iter().zip(self.row(p)).enumerate() {
                let mut new = m & !x;
                while new != 0 {
                    scratch.fresh.push((w * 64) as u32 + new.trailing_zeros());
                    new &= new - 1;
                }
            }
            for &q in &scratch.fresh {
                changed |= self.set_pair(p, q);
            }
        }
        changed
    }
}
