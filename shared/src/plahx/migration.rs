//! Migration policy and routing, as separate small objects (pagmo2's `s_policy`, `r_policy`
//! and the archipelago's migration log):
//!
//! - [`select_best`]: which members an island sends (its best, by fitness);
//! - [`fair_replace`]: which members an arriving migrant replaces (the worst, and only when
//!   the migrant is better), at most `rate` per arrival;
//! - [`MigrationMode`]: p2p (one neighbour per migration, in rotation) or broadcast (all);
//! - [`Router`]: the coordinator-side object that takes islands' [`OutputSignal`]s, delivers
//!   migrants along the [`Topology`] and conflict deltas to every other island, and keeps the
//!   [`MigrationRecord`] log.

use super::island::Member;
use super::signal::{InputSignal, IslandId, Mailbox, Migrant};
use super::topology::Topology;
use serde::{Deserialize, Serialize};

/// How many neighbours receive one island's emigrants.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum MigrationMode {
    /// One out-neighbour per migration, taking turns (migration n goes to neighbour n mod d).
    #[default]
    P2p,
    /// Every out-neighbour gets a copy.
    Broadcast,
}

/// The `count` best members (lowest fitness; ties to the lower index) as migrants.
///
/// ```
/// use plahx_core::plahx::{select_best, Fitness, Member};
/// let m = |score| Member { genome: vec![score], fitness: Fitness { unsolved: true, score, subspace: 5 }, wanted: vec![] };
/// let picked = select_best(&[m(9), m(2), m(5)], 2);
/// assert_eq!(picked.iter().map(|x| x.genome[0]).collect::<Vec<_>>(), vec![2, 5]);
/// ```
pub fn select_best(members: &[Member], count: usize) -> Vec<Migrant> {
    let mut order: Vec<usize> = (0..members.len()).collect();
    order.sort_by_key(|&i| (members[i].fitness, i));
    order
        .into_iter()
        .take(count)
        .map(|i| Migrant {
            genome: members[i].genome.clone(),
            fitness: members[i].fitness,
        })
        .collect()
}

/// Lets up to `rate` of `incoming` (best first) replace the worst members, each only if it is
/// strictly better than the member it replaces. Returns how many were replaced.
///
/// ```
/// use plahx_core::plahx::{fair_replace, Fitness, Member, Migrant};
/// let f = |score| Fitness { unsolved: true, score, subspace: 5 };
/// let mut members = vec![Member { genome: vec![1], fitness: f(4), wanted: vec![] }, Member { genome: vec![2], fitness: f(8), wanted: vec![] }];
/// let incoming = vec![Migrant { genome: vec![3], fitness: f(6) }, Migrant { genome: vec![4], fitness: f(9) }];
/// assert_eq!(fair_replace(&mut members, incoming, 2), 1); // 6 beats 8; 9 beats nobody
/// assert_eq!(members[1].genome, vec![3]);
/// ```
pub fn fair_replace(members: &mut [Member], mut incoming: Vec<Migrant>, rate: usize) -> usize {
    incoming.sort_by_key(|m| m.fitness);
    let mut replaced = 0;
    for migrant in incoming.into_iter().take(rate) {
        let Some(worst) = (0..members.len()).max_by_key(|&i| (members[i].fitness, i)) else {
            break;
        };
        if migrant.fitness >= members[worst].fitness {
            break;
        }
        members[worst] = Member {
            genome: migrant.genome,
            fitness: migrant.fitness,
            wanted: Vec::new(),
        };
        replaced += 1;
    }
    replaced
}

/// One migrant's journey, for the migration log.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MigrationRecord {
    pub generation: u32,
    pub source: IslandId,
    pub destination: IslandId,
    /// [`genome_hash`] of the migrant.
    pub genome_hash: u64,
}

/// A hash of a genome that is the same in every process and build (FNV-1a over the indices).
///
/// ```
/// use plahx_core::plahx::genome_hash;
/// assert_eq!(genome_hash(&[1, 2]), genome_hash(&[1, 2]));
/// assert_ne!(genome_hash(&[1, 2]), genome_hash(&[2, 1]));
/// ```
pub fn genome_hash(genome: &[u32]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &a in genome {
        for b in a.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

/// Delivers what islands send: migrants along the topology, conflict deltas to all others.
/// Mail routed in generation m is delivered at the start of generation m + 1.
#[derive(Clone, Debug)]
pub struct Router {
    topology: Topology,
    mode: MigrationMode,
    islands: u32,
    /// Migrations each island has sent so far (p2p rotates through the neighbours by it).
    sent: Vec<u32>,
    pending: Mailbox,
    log: Vec<MigrationRecord>,
}

impl Router {
    pub fn new(topology: Topology, mode: MigrationMode, islands: u32) -> Router {
        Router {
            topology,
            mode,
            islands,
            sent: vec![0; islands as usize],
            pending: Mailbox::new(),
            log: Vec::new(),
        }
    }

    /// Routes emigrants of island `from`.
    ///
    /// ```
    /// use plahx_core::plahx::{Fitness, InputSignal, MigrationMode, Migrant, Router, Topology};
    /// let mut r = Router::new(Topology::Full, MigrationMode::P2p, 3);
    /// let m = vec![Migrant { genome: vec![7], fitness: Fitness::UNKNOWN }];
    /// r.migrants(0, 5, m.clone());
    /// r.migrants(0, 10, m);
    /// let mail = r.take_mail();
    /// assert_eq!(mail[&1].len(), 1); // first migration to neighbour 1,
    /// assert_eq!(mail[&2].len(), 1); // the second to neighbour 2
    /// assert_eq!(r.log().len(), 2);
    /// ```
    pub fn migrants(&mut self, from: IslandId, generation: u32, migrants: Vec<Migrant>) {
        let neighbours = self.topology.neighbours(from, self.islands);
        if neighbours.is_empty() || migrants.is_empty() {
            return;
        }
        let turn = &mut self.sent[from as usize];
        let destinations = match self.mode {
            MigrationMode::Broadcast => neighbours,
            MigrationMode::P2p => vec![neighbours[*turn as usize % neighbours.len()]],
        };
        *turn += 1;
        for d in destinations {
            for m in &migrants {
                self.log.push(MigrationRecord {
                    generation,
                    source: from,
                    destination: d,
                    genome_hash: genome_hash(&m.genome),
                });
            }
            self.pending
                .entry(d)
                .or_default()
                .push(InputSignal::Migrants {
                    from,
                    generation,
                    migrants: migrants.clone(),
                });
        }
    }

    /// Routes conflicts observed by island `from` to every other island.
    pub fn conflict_deltas(
        &mut self,
        from: IslandId,
        generation: u32,
        events: Vec<super::ConflictEvent>,
    ) {
        if events.is_empty() {
            return;
        }
        for d in (0..self.islands).filter(|&d| d != from) {
            self.pending
                .entry(d)
                .or_default()
                .push(InputSignal::ConflictDeltas {
                    from,
                    generation,
                    events: events.clone(),
                });
        }
    }

    /// The mail for the next generation; the router starts collecting anew.
    pub fn take_mail(&mut self) -> Mailbox {
        std::mem::take(&mut self.pending)
    }

    pub fn log(&self) -> &[MigrationRecord] {
        &self.log
    }

    pub fn into_log(self) -> Vec<MigrationRecord> {
        self.log
    }
}
