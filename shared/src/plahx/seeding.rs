//! The initial population: the paper's random genomes, or genomes guided by the delete
//! relaxation of s_I ([`super::Guidance`]).
//!
//! Random subspaces of a large task almost never hold a plan: a plan needs a few specific
//! actions out of thousands. The relaxed plan of s_I and LM-cut's landmarks name actions
//! every plan (landmarks) or a typical plan (relaxed plan) needs, so a guided genome starts
//! near a subspace that holds one, and growth (`growth.rs`) adds what is still missing.
//!
//! Member k of an island with n members is guided when k < ⌈share·n⌉, cycling through three
//! kinds so that guided members differ:
//! - `RelaxedPlan`: the relaxed plan's non-critical actions;
//! - `Landmarks`: one action drawn uniformly from each landmark that no critical action
//!   already hits (a hitting set of the landmarks: a natural minimal subspace);
//! - `Both`: the union of the two.
//!
//! Guided genomes keep the paper's bounds: at least min_len actions (padded with random pool
//! actions), at most max_len (the first max_len of the relaxed plan and landmark actions).

use super::config::{PlahxConfig, Seeding};
use super::genome::ActionSpace;
use super::guidance::Guidance;
use rand::Rng;

/// What an initial genome is made from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeedKind {
    Random,
    RelaxedPlan,
    Landmarks,
    Both,
}

/// The kind of member `k` of an island of `size` under `config`.
///
/// ```
/// use plahx_core::plahx::{seed_kind, PlahxConfig, SeedKind};
/// let c = PlahxConfig { guided_share: 0.5, ..PlahxConfig::default() };
/// let kinds: Vec<SeedKind> = (0..5).map(|k| seed_kind(&c, k, 5)).collect();
/// assert_eq!(kinds, [SeedKind::RelaxedPlan, SeedKind::Landmarks, SeedKind::Both,
///                    SeedKind::Random, SeedKind::Random]);
/// assert_eq!(seed_kind(&PlahxConfig::paper(), 0, 5), SeedKind::Random);
/// ```
pub fn seed_kind(config: &PlahxConfig, k: usize, size: usize) -> SeedKind {
    let guided = (config.guided_share * size as f64).ceil() as usize;
    if config.seeding == Seeding::Random || k >= guided {
        return SeedKind::Random;
    }
    [SeedKind::RelaxedPlan, SeedKind::Landmarks, SeedKind::Both][k % 3]
}

/// An initial genome of the given kind.
pub fn initial_genome(
    kind: SeedKind,
    space: &ActionSpace,
    guidance: &Guidance,
    rng: &mut impl Rng,
) -> Vec<u32> {
    let mut genome: Vec<u32> = match kind {
        SeedKind::Random => return space.random_genome(rng),
        SeedKind::RelaxedPlan => guided_actions(space, &guidance.relaxed_plan),
        SeedKind::Landmarks => landmark_hits(space, guidance, rng),
        SeedKind::Both => {
            let mut g = guided_actions(space, &guidance.relaxed_plan);
            g.extend(landmark_hits(space, guidance, rng));
            g
        }
    };
    genome.sort_unstable();
    genome.dedup();
    genome.truncate(space.max_len);
    pad(&mut genome, space, rng);
    genome
}

/// The non-critical actions of `actions` (critical ones are in every subspace anyway).
fn guided_actions(space: &ActionSpace, actions: &[u32]) -> Vec<u32> {
    actions
        .iter()
        .copied()
        .filter(|&a| !space.is_critical(a))
        .collect()
}

/// One uniformly drawn action of every landmark that no critical action hits.
fn landmark_hits(space: &ActionSpace, guidance: &Guidance, rng: &mut impl Rng) -> Vec<u32> {
    let mut hits = Vec::new();
    for cut in &guidance.landmarks {
        if cut.is_empty() || cut.iter().any(|&a| space.is_critical(a)) {
            continue;
        }
        hits.push(cut[rng.gen_range(0..cut.len())]);
    }
    hits
}

/// Fills `genome` up to min_len with random pool actions it lacks.
fn pad(genome: &mut Vec<u32>, space: &ActionSpace, rng: &mut impl Rng) {
    while genome.len() < space.min_len {
        let a = space.pool[rng.gen_range(0..space.pool.len())];
        if !genome.contains(&a) {
            genome.push(a);
        }
    }
}
