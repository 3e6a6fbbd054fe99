//! An island: a sub-population with its own conflict recorder and random stream, which
//! evolves one generation at a time and talks to the others only through signals.

use super::config::{ConflictMode, PlahxConfig};
use super::conflicts::{ConflictEvent, ConflictRecorder};
use super::exchange::{IslandId, IslandLink, Migrant, Signal};
use super::genome::ActionSpace;
use super::local::{Fitness, LocalResult};
use crate::ground::GroundTask;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// An individual x^(i) and the fitness of its last evaluation (offspring inherit their first
/// parent's until they are searched).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Member {
    pub genome: Vec<u32>,
    pub fitness: Fitness,
}

pub struct Island {
    pub id: IslandId,
    pub members: Vec<Member>,
    pub recorder: ConflictRecorder,
    rng: ChaCha8Rng,
    membership: Vec<bool>,
}

/// What an island reports of one generation.
#[derive(Clone, Debug, Default)]
pub struct GenerationSummary {
    pub plans: usize,
    pub conflicts: usize,
}

impl Island {
    /// `size` random individuals; the random stream depends only on (seed, island id).
    pub fn new(id: IslandId, size: usize, space: &ActionSpace, config: &PlahxConfig) -> Island {
        let mut rng = ChaCha8Rng::seed_from_u64(
            config.seed ^ (0x9E37_79B9_7F4A_7C15u64.wrapping_mul(id as u64 + 1)),
        );
        let members = (0..size)
            .map(|_| Member {
                genome: space.random_genome(&mut rng),
                fitness: Fitness::UNKNOWN,
            })
            .collect();
        Island {
            id,
            members,
            recorder: ConflictRecorder::new(space.actions, config.tau, config.weight_floor),
            rng,
            membership: Vec::new(),
        }
    }

    /// Applies delivered signals. Returns `true` if the coordinator asked to stop.
    pub fn absorb(
        &mut self,
        signals: Vec<Signal>,
        generation: usize,
        config: &PlahxConfig,
    ) -> bool {
        let mut stop = false;
        for s in signals {
            match s {
                Signal::Migrants { migrants, .. } => {
                    for m in migrants {
                        // The best of the sender replace the worst here.
                        if let Some(worst) =
                            (0..self.members.len()).max_by_key(|&i| self.members[i].fitness)
                        {
                            self.members[worst] = Member {
                                genome: m.genome,
                                fitness: m.fitness,
                            };
                        }
                    }
                }
                Signal::ConflictDeltas { events, .. } => {
                    let rho = config.rho(generation);
                    for e in events {
                        self.recorder.penalize(e, rho);
                    }
                }
                Signal::Stop => stop = true,
                Signal::PlanFound { .. } | Signal::Bound { .. } => {}
            }
        }
        stop
    }

    /// Everything after the local searches of generation `generation` (1-based): fitness,
    /// plans, conflicts, migration, and the global search that replaces each member by its
    /// offspring. `results[i]` belongs to `members[i]`.
    pub fn finish_generation(
        &mut self,
        generation: usize,
        results: &[LocalResult],
        task: &GroundTask,
        space: &ActionSpace,
        config: &PlahxConfig,
        link: &dyn IslandLink,
    ) -> GenerationSummary {
        let mut summary = GenerationSummary::default();
        for (i, r) in results.iter().enumerate() {
            self.members[i].fitness = r.fitness;
            if let Some((plan, cost)) = &r.plan {
                // The precondition and goal tests of the paper's plan evaluation.
                let valid = task
                    .simulate(plan)
                    .map(|end| task.is_goal(&end))
                    .unwrap_or(false);
                if valid {
                    summary.plans += 1;
                    link.publish(
                        self.id,
                        Signal::PlanFound {
                            from: self.id,
                            individual: i as u32,
                            generation: generation as u32,
                            cost: *cost,
                            plan: plan.clone(),
                        },
                    );
                } else {
                    tracing::error!(
                        island = self.id,
                        individual = i,
                        "local search returned an invalid plan; discarded"
                    );
                }
            }
        }
        if config.conflicts == ConflictMode::Search {
            let events: Vec<ConflictEvent> = results
                .iter()
                .flat_map(|r| r.events.iter().copied())
                .collect();
            let rho = config.rho(generation);
            for &e in &events {
                self.recorder.penalize(e, rho);
            }
            summary.conflicts = events.len();
            if config.islands > 1 && !events.is_empty() {
                link.publish(
                    self.id,
                    Signal::ConflictDeltas {
                        from: self.id,
                        generation: generation as u32,
                        events,
                    },
                );
            }
        }
        if config.islands > 1 && generation % config.migrate_every == 0 {
            let mut order: Vec<usize> = (0..self.members.len()).collect();
            order.sort_by_key(|&i| (self.members[i].fitness, i));
            let migrants = order
                .iter()
                .take(config.migrants)
                .map(|&i| Migrant {
                    genome: self.members[i].genome.clone(),
                    fitness: self.members[i].fitness,
                })
                .collect();
            link.publish(
                self.id,
                Signal::Migrants {
                    from: self.id,
                    generation: generation as u32,
                    migrants,
                },
            );
        }
        let p_mut = config.mutation_probability(generation);
        let n = self.members.len();
        let offspring: Vec<Member> = (0..n)
            .map(|i| {
                let j = if n > 1 {
                    let j = self.rng.gen_range(0..n - 1);
                    if j >= i {
                        j + 1
                    } else {
                        j
                    }
                } else {
                    i
                };
                let genome = space.offspring(
                    &self.members[i].genome,
                    &self.members[j].genome,
                    &self.recorder,
                    p_mut,
                    &mut self.rng,
                    &mut self.membership,
                );
                Member {
                    genome,
                    fitness: self.members[i].fitness,
                }
            })
            .collect();
        self.members = offspring;
        summary
    }
}
