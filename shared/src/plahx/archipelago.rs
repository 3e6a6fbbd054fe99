//! The coordinator's view of the islands: an [`Archipelago`] runs generation m on all of them
//! with the mail routed to each, and returns their reports. Where the islands live is its
//! business: [`LocalArchipelago`] holds them in this process and runs them on a rayon pool;
//! the cluster's archipelago (crate `plahx-coordinator`) sends the step to worker processes.
//! The driver ([`super::driver`]) owns everything else and is the same for both.

use super::error::PlahxError;
use super::island::{Island, IslandContext};
use super::signal::{GenerationStep, IslandId, IslandReport, Mailbox};

/// A set of islands that can run a generation.
pub trait Archipelago {
    /// The global ids of the islands, ascending.
    fn island_ids(&self) -> Vec<IslandId>;

    /// Runs `step` on every island, each with its mail (missing = none), and returns one
    /// report per island in ascending island order.
    fn evolve(
        &mut self,
        step: &GenerationStep,
        mail: Mailbox,
    ) -> Result<Vec<IslandReport>, PlahxError>;
}

/// Island sizes for N_pop individuals over K islands: as even as possible, the first
/// N_pop mod K islands one larger.
///
/// ```
/// assert_eq!(plahx_core::plahx::island_sizes(10, 4), vec![3, 3, 2, 2]);
/// ```
pub fn island_sizes(population: usize, islands: usize) -> Vec<usize> {
    (0..islands)
        .map(|k| population / islands + usize::from(k < population % islands))
        .collect()
}

/// Every island in this process; local searches on a rayon pool of `config.threads`.
pub struct LocalArchipelago<'c, 't> {
    ctx: &'c IslandContext<'t>,
    islands: Vec<Island>,
    pool: Option<rayon::ThreadPool>,
}

impl<'c, 't> LocalArchipelago<'c, 't> {
    /// The run's islands 0..K, freshly seeded.
    pub fn new(ctx: &'c IslandContext<'t>) -> Result<Self, PlahxError> {
        let islands = island_sizes(ctx.config.population, ctx.config.islands)
            .into_iter()
            .enumerate()
            .map(|(k, size)| Island::new(k as IslandId, size, ctx))
            .collect();
        Self::with_islands(ctx, islands)
    }

    /// An archipelago of given islands (a worker's share, or restored snapshots).
    pub fn with_islands(
        ctx: &'c IslandContext<'t>,
        mut islands: Vec<Island>,
    ) -> Result<Self, PlahxError> {
        islands.sort_by_key(|i| i.id);
        let threads = ctx.config.threads;
        let pool = if threads > 1 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .map_err(|e| PlahxError::ThreadPool {
                        threads,
                        reason: e.to_string(),
                    })?,
            )
        } else {
            None
        };
        Ok(LocalArchipelago { ctx, islands, pool })
    }

    pub fn islands(&self) -> &[Island] {
        &self.islands
    }

    pub fn into_islands(self) -> Vec<Island> {
        self.islands
    }
}

impl Archipelago for LocalArchipelago<'_, '_> {
    fn island_ids(&self) -> Vec<IslandId> {
        self.islands.iter().map(|i| i.id).collect()
    }

    fn evolve(
        &mut self,
        step: &GenerationStep,
        mut mail: Mailbox,
    ) -> Result<Vec<IslandReport>, PlahxError> {
        if let Some((&id, _)) = mail
            .iter()
            .find(|(&id, _)| self.islands.binary_search_by_key(&id, |i| i.id).is_err())
        {
            return Err(PlahxError::Island {
                island: id,
                reason: "mail for an island this archipelago does not hold".into(),
            });
        }
        let ctx = self.ctx;
        let work: Vec<(&mut Island, Vec<_>)> = self
            .islands
            .iter_mut()
            .map(|isl| {
                let inbox = mail.remove(&isl.id).unwrap_or_default();
                (isl, inbox)
            })
            .collect();
        let run = |work: Vec<(&mut Island, Vec<_>)>| -> Vec<IslandReport> {
            use rayon::prelude::*;
            work.into_par_iter()
                .map(|(isl, inbox)| isl.evolve(ctx, step, inbox))
                .collect()
        };
        Ok(match &self.pool {
            Some(pool) => pool.install(|| run(work)),
            None => work
                .into_iter()
                .map(|(isl, inbox)| isl.evolve(ctx, step, inbox))
                .collect(),
        })
    }
}
