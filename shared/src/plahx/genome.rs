//! Individuals and their variation: the paper's encoding (Eq. encoding) and the three steps of
//! the global search (pairwise union, compatibility-guided sampling, mutation addition).
//!
//! A genome x^(i) is a sequence of distinct ground-action indices. Critical actions are added
//! to every subspace at search time, so genomes never contain them: genome slots are spent on
//! the rest of A, and the bounds 3 ≤ l_i ≤ l_max apply to the genome itself. When fewer than 3
//! non-critical actions exist, every genome holds all of them.

use super::conflicts::ConflictRecorder;
use crate::ground::GroundTask;
use rand::Rng;

/// The action space the population partitions.
#[derive(Clone, Debug)]
pub struct ActionSpace {
    /// |A|.
    pub actions: usize,
    /// Actions that add a goal fact or are applicable in the initial state, ascending.
    pub critical: Vec<u32>,
    is_critical: Vec<bool>,
    /// A minus the critical actions, ascending: what genomes are drawn from.
    pub pool: Vec<u32>,
    /// The genome length bounds actually used: min(3, |pool|) and min(l_max, |pool|).
    pub min_len: usize,
    pub max_len: usize,
}

impl ActionSpace {
    /// Computes the critical actions of `task` and the genome bounds for `l_max`.
    ///
    /// ```
    /// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
    /// use plahx_core::plahx::ActionSpace;
    /// # let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) :effect (and (at ?y) (not (at ?x)))))");
    /// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c) (:init (at a) (link a b) (link b a) (link b c)) (:goal (at c)))");
    /// let g = ground(&parse_task(&d, &p).unwrap().0);
    /// let space = ActionSpace::new(&g, 5);
    /// let names: Vec<&str> = space.critical.iter().map(|&a| g.actions[a as usize].name.as_str()).collect();
    /// assert_eq!(names, ["(go a b)", "(go b c)"]); // applicable initially; adds the goal
    /// assert_eq!(space.pool.len(), 1);            // (go b a)
    /// ```
    pub fn new(task: &GroundTask, l_max: usize) -> ActionSpace {
        let init: rustc_hash::FxHashSet<u32> = task.init.iter().copied().collect();
        let is_critical: Vec<bool> = task
            .actions
            .iter()
            .map(|a| {
                let adds_goal = a.add.iter().any(|f| task.goal.binary_search(f).is_ok());
                let applicable = a.pre.iter().all(|f| init.contains(f))
                    && !a.pre_neg.iter().any(|f| init.contains(f));
                adds_goal || applicable
            })
            .collect();
        let critical: Vec<u32> = (0..task.actions.len() as u32)
            .filter(|&a| is_critical[a as usize])
            .collect();
        let pool: Vec<u32> = (0..task.actions.len() as u32)
            .filter(|&a| !is_critical[a as usize])
            .collect();
        let max_len = l_max.min(pool.len());
        ActionSpace {
            actions: task.actions.len(),
            min_len: 3.min(max_len),
            max_len,
            critical,
            is_critical,
            pool,
        }
    }

    pub fn is_critical(&self, a: u32) -> bool {
        self.is_critical[a as usize]
    }

    /// A random genome: length uniform in [min_len, max_len], distinct actions from the pool.
    pub fn random_genome(&self, rng: &mut impl Rng) -> Vec<u32> {
        let len = rng.gen_range(self.min_len..=self.max_len);
        rand::seq::index::sample(rng, self.pool.len(), len)
            .into_iter()
            .map(|i| self.pool[i])
            .collect()
    }

    /// `genome` followed by pool actions it lacks, drawn uniformly, up to a length uniform in
    /// [its length, max_len]: a member's share of a wider space (`widening.rs`), with lengths
    /// spread as [`random_genome`](Self::random_genome) spreads them.
    pub fn padded(&self, genome: &[u32], rng: &mut impl Rng) -> Vec<u32> {
        let target = rng.gen_range(genome.len().min(self.max_len)..=self.max_len);
        let mut held = vec![false; self.actions];
        for &a in genome {
            held[a as usize] = true;
        }
        let lacking: Vec<u32> = self
            .pool
            .iter()
            .copied()
            .filter(|&a| !held[a as usize])
            .collect();
        let extra = target.saturating_sub(genome.len()).min(lacking.len());
        let mut out = genome.to_vec();
        out.extend(
            rand::seq::index::sample(rng, lacking.len(), extra)
                .into_iter()
                .map(|i| lacking[i]),
        );
        out
    }

    /// The subspace A^(i) a genome stands for: genome ∪ critical actions, ascending.
    pub fn subspace(&self, genome: &[u32]) -> Vec<u32> {
        let mut s = Vec::with_capacity(genome.len() + self.critical.len());
        s.extend_from_slice(genome);
        s.extend_from_slice(&self.critical);
        s.sort_unstable();
        s.dedup();
        s
    }

    /// One offspring of x^(i) and partner x^(j) (the paper's global search, steps 1–3).
    ///
    /// 1. C = A^(i) ∪ A^(j) (genomes only; critical actions are implicit).
    /// 2. k uniform in [min(l_i, l_j), max(l_i, l_j)]; k actions of C without replacement,
    ///    with probability ∝ ω(a) = Σ_{a'∈C∖{a}} w(a, a') (Efraimidis–Spirakis keys).
    /// 3. With probability `p_mut`, one action of A ∖ C drawn ∝ ω is appended; at l_max it
    ///    replaces the offspring's least compatible action instead, so the bounds hold.
    pub fn offspring(
        &self,
        x_i: &[u32],
        x_j: &[u32],
        weights: &ConflictRecorder,
        p_mut: f64,
        rng: &mut impl Rng,
        scratch: &mut Vec<bool>,
    ) -> Vec<u32> {
        let mut union: Vec<u32> = x_i.iter().chain(x_j).copied().collect();
        union.sort_unstable();
        union.dedup();
        scratch.clear();
        scratch.resize(self.actions, false);
        for &a in &union {
            scratch[a as usize] = true;
        }
        let in_c = |a: u32| scratch[a as usize];
        let (lo, hi) = (x_i.len().min(x_j.len()), x_i.len().max(x_j.len()));
        let k = rng
            .gen_range(lo..=hi)
            .min(union.len())
            .max(self.min_len.min(union.len()));
        let omega: Vec<f64> = union
            .iter()
            .map(|&a| weights.omega(a, in_c, union.len()))
            .collect();
        let mut child = weighted_sample(&union, &omega, k, rng);
        self.mutate(&mut child, &union, weights, p_mut, rng, scratch);
        child
    }

    /// Plan recombination (directed variation): the union of two plan-holders' genomes, so
    /// that the subspace holds both plans; over max_len, max_len of its actions are sampled
    /// ∝ ω as in [`offspring`](Self::offspring). Then the paper's mutation.
    pub fn recombine(
        &self,
        x_i: &[u32],
        x_j: &[u32],
        weights: &ConflictRecorder,
        p_mut: f64,
        rng: &mut impl Rng,
        scratch: &mut Vec<bool>,
    ) -> Vec<u32> {
        let mut union: Vec<u32> = x_i.to_vec();
        for &a in x_j {
            if !x_i.contains(&a) {
                union.push(a);
            }
        }
        scratch.clear();
        scratch.resize(self.actions, false);
        for &a in &union {
            scratch[a as usize] = true;
        }
        let mut child = if union.len() <= self.max_len {
            union.clone()
        } else {
            let omega: Vec<f64> = union
                .iter()
                .map(|&a| weights.omega(a, |b| scratch[b as usize], union.len()))
                .collect();
            weighted_sample(&union, &omega, self.max_len, rng)
        };
        self.mutate(&mut child, &union, weights, p_mut, rng, scratch);
        child
    }

    /// Step 3 of the variation: with probability `p_mut`, one action of A ∖ C drawn ∝ ω is
    /// appended to `child`; at l_max it replaces the child's least compatible action instead.
    /// `scratch` marks C = `union` on entry.
    fn mutate(
        &self,
        child: &mut Vec<u32>,
        union: &[u32],
        weights: &ConflictRecorder,
        p_mut: f64,
        rng: &mut impl Rng,
        scratch: &[bool],
    ) {
        let in_c = |a: u32| scratch[a as usize];
        if rng.gen_bool(p_mut.clamp(0.0, 1.0)) {
            let outside: Vec<u32> = self.pool.iter().copied().filter(|&a| !in_c(a)).collect();
            if !outside.is_empty() {
                let w: Vec<f64> = outside
                    .iter()
                    .map(|&a| weights.omega(a, in_c, union.len()))
                    .collect();
                let new = weighted_sample(&outside, &w, 1, rng)[0];
                if child.len() < self.max_len {
                    child.push(new);
                } else if !child.is_empty() {
                    let child_set: Vec<bool> = {
                        let mut v = vec![false; self.actions];
                        for &a in child.iter() {
                            v[a as usize] = true;
                        }
                        v
                    };
                    let worst = (0..child.len())
                        .min_by(|&x, &y| {
                            let wx =
                                weights.omega(child[x], |a| child_set[a as usize], child.len());
                            let wy =
                                weights.omega(child[y], |a| child_set[a as usize], child.len());
                            wx.total_cmp(&wy)
                        })
                        .unwrap();
                    child[worst] = new;
                }
            }
        }
    }
}

/// Draws `k` distinct items with probability proportional to `weights` (Efraimidis–Spirakis:
/// the k largest keys u^(1/w)). Items of weight 0 come last, in random order; if every weight
/// is 0 the draw is uniform.
///
/// ```
/// use rand::SeedableRng;
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
/// let picked = plahx_core::plahx::weighted_sample(&[10, 20, 30], &[1.0, 0.0, 1.0], 2, &mut rng);
/// let mut sorted = picked.clone();
/// sorted.sort();
/// assert_eq!(sorted, vec![10, 30]);
/// ```
pub fn weighted_sample(items: &[u32], weights: &[f64], k: usize, rng: &mut impl Rng) -> Vec<u32> {
    let mut keyed: Vec<(f64, f64, u32)> = items
        .iter()
        .zip(weights)
        .map(|(&a, &w)| {
            let u: f64 = rng.gen::<f64>().max(f64::MIN_POSITIVE);
            let key = if w > 0.0 {
                u.ln() / w
            } else {
                f64::NEG_INFINITY
            };
            (key, u, a)
        })
        .collect();
    keyed.sort_by(|x, y| y.0.total_cmp(&x.0).then(y.1.total_cmp(&x.1)));
    keyed.into_iter().take(k).map(|(_, _, a)| a).collect()
}
