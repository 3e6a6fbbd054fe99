//! An island: a sub-population with its own conflict recorder, memo and random stream, which
//! runs one generation at a time ([`Island::evolve`]) and talks to the rest of the run only
//! through signals. The same code runs in one process and in a cluster worker.
//!
//! One generation, in order:
//! 1. absorb the mail (migrants by fair replacement, other islands' conflicts with ρ(m));
//! 2. evaluate every member: the subspace genome ∪ critical is searched by A* + hFF under the
//!    generation's bound, once per distinct subspace, unless the memo of earlier generations
//!    already answers it; once a search returns a plan at LM-cut(s_I), the optimum, the
//!    members after it are skipped and the island stops (the run ends at this barrier);
//! 3. report plans, apply and report this generation's conflicts, and send emigrants;
//! 4. replace each member by its offspring (pairwise union, compatibility-guided sampling,
//!    mutation; with `variation = "directed"`, failed members grow by their wanted actions
//!    and plan-holders explore around their plan or recombine it, see `growth.rs`).
//!    Before that, an island whose searches keep exhausting their subspaces without a plan
//!    widens l_max and its budget (`widening.rs`).
//!
//! [`Island::evolve`] is [`Island::open`] (step 1 and the verdicts of step 2), the searches,
//! and [`Island::close`] (the rest); a cluster worker may run some of the searches in another
//! process (`generation.rs`).
//!
//! Step 2 may run on several threads; nothing it reads is written during the generation, so
//! the island's state after `evolve` depends only on its state before and its inputs. An
//! island serialises whole ([`Island::snapshot`]), so a checkpoint can be moved to another
//! process and continued there with the same result.

use super::config::{ConflictMode, Effort, PlahxConfig, Seeding, Variation};
use super::conflicts::{ConflictEvent, ConflictRecorder};
use super::effort::Budgets;
use super::error::PlahxError;
use super::generation::{OpenGeneration, SearchJob, Verdict};
use super::genome::ActionSpace;
use super::growth::{around_plan, grown, plan_genome};
use super::guidance::Guidance;
use super::local::{Fitness, LocalResult};
use super::memo::{subspace_key, Memo, MemoEntry};
use super::migration::{fair_replace, select_best};
use super::rescue::{greedy_probe, rescues};
use super::seeding::{initial_genome, seed_kind};
use super::signal::{
    GenerationStats, GenerationStep, InputSignal, IslandId, IslandReport, OutputSignal,
};
use super::widening::Widening;
use super::workspace::{LocalWorkspace, WorkspacePool};
use crate::ground::GroundTask;
use crate::search::{SearchTask, SharedBound};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustc_hash::FxHashMap;
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, OnceLock};

/// An individual x^(i) and the fitness of its last evaluation (offspring inherit their first
/// parent's until they are searched).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Member {
    pub genome: Vec<u32>,
    pub fitness: Fitness,
    /// Actions the member's last failed search was missing (directed variation adds them to
    /// its offspring); empty otherwise.
    #[serde(default)]
    pub wanted: Vec<u32>,
}

/// What every island of a run shares, read-only: the task, the action space, the parameters,
/// and the signals that stop searches from outside.
pub struct IslandContext<'t> {
    pub task: &'t GroundTask,
    /// The search view over every action (growth's relaxed plans explore it).
    pub full_view: SearchTask<'t>,
    pub space: ActionSpace,
    pub config: PlahxConfig,
    /// Set by Ctrl-C or the coordinator: searches stop at once.
    pub cancel: Arc<AtomicBool>,
    /// f_global as this process sees it, lowered by every plan found here (read by local
    /// searches under [`BoundSharing::Immediate`] only).
    pub live_bound: SharedBound,
    /// Evaluate members on the current rayon pool.
    pub parallel: bool,
    /// The relaxed plan and landmarks of s_I (empty unless seeding or effort need them).
    pub guidance: Guidance,
    /// The expansion budgets of the run.
    pub budgets: Budgets,
    /// The memory of finished local searches, which the next generation's threads reuse.
    pub workspaces: WorkspacePool,
    /// The greedy probe's plan (`rescue.rs`), computed when an island first asks for it.
    probe: OnceLock<Option<Vec<u32>>>,
}

impl<'t> IslandContext<'t> {
    /// The context of a run of `config` on `task`.
    pub fn new(task: &'t GroundTask, config: &PlahxConfig) -> IslandContext<'t> {
        let guidance = if needs_guidance(config) {
            Guidance::new(task)
        } else {
            Guidance::default()
        };
        IslandContext::with_guidance(task, config, guidance)
    }

    /// The context of a run whose guidance was already computed (by the driver's process).
    pub fn with_guidance(
        task: &'t GroundTask,
        config: &PlahxConfig,
        guidance: Guidance,
    ) -> IslandContext<'t> {
        let l_max = config.max_subspace.resolve(task.actions.len());
        IslandContext {
            task,
            full_view: SearchTask::new(task),
            space: ActionSpace::new(task, l_max),
            config: config.clone(),
            cancel: Arc::new(AtomicBool::new(false)),
            live_bound: SharedBound::unbounded(),
            parallel: config.threads > 1,
            budgets: Budgets::new(config, &guidance, task.actions.len()),
            guidance,
            workspaces: WorkspacePool::default(),
            probe: OnceLock::new(),
        }
    }

    /// The plan of the greedy probe over all actions with one local budget (`rescue.rs`),
    /// the same in every process; `None` when the probe found none.
    pub fn probe_plan(&self) -> Option<&[u32]> {
        self.probe
            .get_or_init(|| {
                greedy_probe(
                    &self.full_view,
                    self.budgets.local,
                    Some(self.cancel.clone()),
                )
            })
            .as_deref()
    }

    /// A workspace for this thread's local searches, in the memory an earlier one left in
    /// the pool, which it returns there when dropped.
    pub fn workspace(&self) -> LocalWorkspace<'_> {
        LocalWorkspace::pooled(&self.full_view, &self.workspaces)
    }

    pub fn with_cancel(mut self, cancel: Arc<AtomicBool>) -> Self {
        self.cancel = cancel;
        self
    }

    /// Whether searches should not start: Ctrl-C or the coordinator said stop, or the run's
    /// clock (`deadline`) ran out.
    pub fn stopping(&self, deadline: Option<std::time::Instant>) -> bool {
        self.cancel.load(std::sync::atomic::Ordering::Relaxed)
            || deadline.is_some_and(|d| std::time::Instant::now() >= d)
    }

    /// The cost at which a plan is proven optimal, LM-cut(s_I), when the run stops there.
    pub fn proven_optimum(&self) -> Option<u32> {
        self.guidance.lmcut.filter(|_| self.config.stop_at_optimum)
    }
}

/// Whether a run of `config` uses [`Guidance`] (guided seeding or scaled budgets).
pub fn needs_guidance(config: &PlahxConfig) -> bool {
    config.seeding == Seeding::Guided || config.effort == super::config::Effort::Scaled
}

/// A sub-population and everything it remembers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Island {
    pub id: IslandId,
    pub members: Vec<Member>,
    pub recorder: ConflictRecorder,
    rng: ChaCha8Rng,
    memo: Memo,
    /// Set by a `Stop` signal: the rest of the run's searches are skipped.
    stopped: bool,
    /// How far l_max and the local budget have widened (`widening.rs`).
    pub widening: Widening,
    #[serde(skip)]
    scratch: Scratch,
}

/// Mixed into the memo key of a seeking search.
const SEEKING_KEY: u64 = 0x5EE4_1A57_0000_0001;

/// Whether `member` still searches for a first plan in a generation that starts at f_global
/// = `bound` ([`PlahxConfig::keep_seeking`]).
fn seeks(ctx: &IslandContext, bound: u32, member: &Member) -> bool {
    ctx.config.keep_seeking && bound != u32::MAX && member.fitness.unsolved
}

/// The memo key of a search of `subspace`: a seeking search is another search than an
/// improving one of the same subspace.
fn search_key(subspace: &[u32], seeking: bool) -> u64 {
    subspace_key(subspace) ^ if seeking { SEEKING_KEY } else { 0 }
}

/// Reusable working memory of the variation step; not part of the island's state.
#[derive(Clone, Debug, Default)]
struct Scratch(Vec<bool>);

impl PartialEq for Scratch {
    fn eq(&self, _: &Scratch) -> bool {
        true
    }
}

impl Island {
    /// `size` random individuals; the random stream depends only on (seed, island id).
    ///
    /// ```
    /// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
    /// use plahx_core::plahx::{GenerationStep, Island, IslandContext, PlahxConfig};
    /// # let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) :effect (and (at ?y) (not (at ?x)))))");
    /// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c d e) (:init (at a) (link a b) (link b c) (link c d) (link d e) (link b a) (link c b) (link e a)) (:goal (at e)))");
    /// let g = ground(&parse_task(&d, &p).unwrap().0);
    /// let ctx = IslandContext::new(&g, &PlahxConfig::default());
    /// let mut island = Island::new(3, 4, &ctx);
    /// let step = GenerationStep { generation: 1, bound: u32::MAX, time_left: None };
    /// let report = island.evolve(&ctx, &step, Vec::new());
    /// assert_eq!((report.island, report.generation), (3, 1));
    /// assert_eq!(island.members.len(), 4);
    /// let copy = Island::restore(&island.snapshot(), &ctx).unwrap();
    /// assert_eq!(copy, island);
    /// ```
    pub fn new(id: IslandId, size: usize, ctx: &IslandContext) -> Island {
        let mut rng = ChaCha8Rng::seed_from_u64(
            ctx.config.seed ^ (0x9E37_79B9_7F4A_7C15u64.wrapping_mul(id as u64 + 1)),
        );
        let members = (0..size)
            .map(|k| Member {
                genome: initial_genome(
                    seed_kind(&ctx.config, k, size),
                    &ctx.space,
                    &ctx.guidance,
                    &mut rng,
                ),
                fitness: Fitness::UNKNOWN,
                wanted: Vec::new(),
            })
            .collect();
        Island {
            id,
            members,
            recorder: ConflictRecorder::new(
                ctx.space.actions,
                ctx.config.tau,
                ctx.config.weight_floor,
            ),
            rng,
            memo: Memo::default(),
            stopped: false,
            widening: Widening::default(),
            scratch: Scratch::default(),
        }
    }

    /// The island's whole state as bytes (postcard).
    pub fn snapshot(&self) -> Vec<u8> {
        postcard::to_allocvec(self).expect("islands serialise")
    }

    /// An island from [`snapshot`](Self::snapshot) bytes, checked against the task.
    pub fn restore(bytes: &[u8], ctx: &IslandContext) -> Result<Island, PlahxError> {
        let island: Island =
            postcard::from_bytes(bytes).map_err(|e| PlahxError::Snapshot(e.to_string()))?;
        let n = ctx.space.actions as u32;
        if let Some(bad) = island
            .members
            .iter()
            .flat_map(|m| &m.genome)
            .find(|&&a| a >= n)
        {
            return Err(PlahxError::Snapshot(format!(
                "island {} holds action {bad}, but the task has {n} actions",
                island.id
            )));
        }
        Ok(island)
    }

    /// Runs one generation (see the module header) and reports what it found and sends.
    pub fn evolve(
        &mut self,
        ctx: &IslandContext,
        step: &GenerationStep,
        inbox: Vec<InputSignal>,
    ) -> IslandReport {
        let open = self.open(ctx, step, inbox);
        let results = open.run_all(ctx);
        self.close(ctx, open, results)
    }

    /// Steps 1 and the first half of 2: absorbs the mail and decides how each member is
    /// evaluated. The searches it needs are in the returned generation, to be run here or
    /// anywhere else ([`SearchJob`](super::SearchJob)). Only earlier generations' memo
    /// entries are read.
    pub fn open(
        &mut self,
        ctx: &IslandContext,
        step: &GenerationStep,
        inbox: Vec<InputSignal>,
    ) -> OpenGeneration {
        self.absorb(inbox, step.generation as usize, ctx);
        let mut verdicts = Vec::with_capacity(self.members.len());
        let mut keys: Vec<u64> = Vec::new();
        let mut jobs: Vec<SearchJob> = Vec::new();
        let mut first: FxHashMap<u64, usize> = FxHashMap::default();
        for member in &self.members {
            let subspace = ctx.space.subspace(&member.genome);
            let seeking = seeks(ctx, step.bound, member);
            let key = search_key(&subspace, seeking);
            let verdict = if self.stopped {
                Verdict::Skipped
            } else if let Some(f) = self.memo.answer(key, step.bound) {
                Verdict::Memo(f, key)
            } else if let Some(&j) = first.get(&key) {
                Verdict::Duplicate(j)
            } else {
                first.insert(key, jobs.len());
                keys.push(key);
                jobs.push(SearchJob {
                    island: self.id,
                    generation: step.generation,
                    index: jobs.len() as u32,
                    subspace,
                    bound: step.bound,
                    widening: self.widening,
                    seeking,
                });
                Verdict::Searched(jobs.len() - 1)
            };
            verdicts.push(verdict);
        }
        OpenGeneration::new(step, verdicts, keys, jobs)
    }

    /// The rest of step 2, and steps 3 and 4, given the result of each of the generation's
    /// searches (`None`: not run, because the run was stopping or the optimum was proven).
    pub fn close(
        &mut self,
        ctx: &IslandContext,
        open: OpenGeneration,
        results: Vec<Option<LocalResult>>,
    ) -> IslandReport {
        let step = &open.step;
        let m = step.generation as usize;
        let proven_at = open.proven_at();
        let (verdicts, searches) =
            self.settle(open.verdicts, &open.keys, step.bound, proven_at, results);
        let mut stats = GenerationStats::default();
        let mut outputs = Vec::new();
        let directed = ctx.config.variation == Variation::Directed;
        let narrower = self.widening;
        self.widen(ctx, step.bound, &verdicts, &searches);
        let grows = Widening::moves(&ctx.config.max_subspace);
        let space = if grows {
            self.widening.space(&ctx.space)
        } else {
            std::borrow::Cow::Borrowed(&ctx.space)
        };
        for (i, verdict) in verdicts.iter().enumerate() {
            let genome_len = self.members[i].genome.len() as u32;
            let (wanted, plan) = match *verdict {
                Verdict::Searched(j) | Verdict::Duplicate(j) => {
                    (searches[j].wanted.clone(), searches[j].plan.as_ref())
                }
                Verdict::Memo(_, key) if directed => (self.memo.wanted(key).to_vec(), None),
                Verdict::Memo(..) => (Vec::new(), None),
                Verdict::Skipped => (Vec::new(), None),
            };
            self.members[i].wanted = wanted;
            if let (true, Some((plan, _))) = (directed, plan) {
                self.members[i].genome = plan_genome(&space, plan, &self.members[i].genome);
            }
            self.members[i].fitness = match *verdict {
                Verdict::Searched(j) => {
                    let r = &searches[j];
                    stats.searched += 1;
                    stats.genome_len_sum += genome_len as u64;
                    stats.genome_len_max = stats.genome_len_max.max(genome_len);
                    stats.subspace_sum += r.subspace_size as u64;
                    stats.subspace_max = stats.subspace_max.max(r.subspace_size as u32);
                    stats.effective_sum += r.stats.distinct_applied_actions as u64;
                    stats.expanded += r.stats.expanded;
                    stats.generated += r.stats.generated;
                    stats.evaluated += r.stats.evaluated;
                    if let Some((plan, cost)) = &r.plan {
                        outputs.push(OutputSignal::PlanFound {
                            individual: i as u32,
                            generation: step.generation,
                            cost: *cost,
                            plan: plan.clone(),
                        });
                    }
                    r.fitness
                }
                Verdict::Duplicate(j) => {
                    stats.memoised += 1;
                    searches[j].fitness
                }
                Verdict::Memo(f, _) => {
                    stats.memoised += 1;
                    f
                }
                Verdict::Skipped => {
                    stats.skipped += 1;
                    self.members[i].fitness
                }
            };
        }
        if ctx.config.conflicts == ConflictMode::Search {
            let events: Vec<ConflictEvent> = searches
                .iter()
                .flat_map(|r| r.events.iter().copied())
                .collect();
            let rho = ctx.config.rho(m);
            for &e in &events {
                self.recorder.penalize(e, rho);
            }
            stats.conflicts = events.len() as u32;
            if ctx.config.islands > 1 && !events.is_empty() {
                outputs.push(OutputSignal::ConflictDeltas {
                    generation: step.generation,
                    events,
                });
            }
        }
        if ctx.config.islands > 1 && m.is_multiple_of(ctx.config.migrate_every) {
            outputs.push(OutputSignal::Migrants {
                generation: step.generation,
                migrants: select_best(&self.members, ctx.config.migrants),
            });
        }
        if proven_at.is_some() {
            // The run ends at this barrier; offspring would never be evaluated.
            self.stopped = true;
        } else {
            self.vary(ctx, &space, m);
            if grows && self.widening.steps > narrower.steps {
                for member in &mut self.members {
                    member.genome = space.padded(&member.genome, &mut self.rng);
                }
            }
            let found_none = searches.iter().all(|r| r.plan.is_none());
            if rescues(
                ctx.config.rescue_after,
                step.generation,
                step.bound,
                found_none,
            ) {
                self.rescue(ctx, &space);
            }
        }
        stats.conflicted_pairs = self.recorder.conflicted_pairs() as u32;
        stats.widening = self.widening.steps;
        IslandReport {
            island: self.id,
            generation: step.generation,
            outputs,
            stats,
        }
    }

    /// Applies delivered signals at the start of generation `m`.
    fn absorb(&mut self, inbox: Vec<InputSignal>, m: usize, ctx: &IslandContext) {
        for s in inbox {
            match s {
                InputSignal::Migrants { migrants, .. } => {
                    fair_replace(&mut self.members, migrants, ctx.config.replace_rate);
                }
                InputSignal::ConflictDeltas { events, .. } => {
                    let rho = ctx.config.rho(m);
                    for e in events {
                        self.recorder.penalize(e, rho);
                    }
                }
                InputSignal::Bound { value } => {
                    ctx.live_bound.offer(value);
                }
                InputSignal::Stop => self.stopped = true,
            }
        }
    }

    /// Drops the results after the first proving search, remembers the completed searches
    /// in the memo, and marks the members of searches that did not complete as skipped.
    fn settle(
        &mut self,
        mut verdicts: Vec<Verdict>,
        keys: &[u64],
        bound: u32,
        proven_at: Option<usize>,
        mut results: Vec<Option<LocalResult>>,
    ) -> (Vec<Verdict>, Vec<LocalResult>) {
        if let Some(p) = proven_at {
            for r in results.iter_mut().skip(p + 1) {
                *r = None;
            }
        }
        // A search stopped from outside says nothing about its subspace: its members count
        // as skipped, and the memo does not keep it.
        let mut searches = Vec::with_capacity(results.len());
        let mut done = vec![false; results.len()];
        for (j, r) in results.into_iter().enumerate() {
            let r = match r {
                Some(r) if !r.interrupted => r,
                _ => {
                    searches.push(LocalResult::default());
                    continue;
                }
            };
            done[j] = true;
            if r.stats.expanded > 0 || r.plan.is_some() || r.fitness.score == u32::MAX {
                self.memo.insert(
                    keys[j],
                    MemoEntry {
                        bound,
                        fitness: r.fitness,
                        wanted: r.wanted.clone(),
                    },
                );
            }
            searches.push(r);
        }
        for v in verdicts.iter_mut() {
            if let Verdict::Searched(j) | Verdict::Duplicate(j) = *v {
                if !done[j] {
                    *v = Verdict::Skipped;
                }
            }
        }
        (verdicts, searches)
    }

    /// Gives the last member the greedy probe's plan as its genome (`rescue.rs`).
    fn rescue(&mut self, ctx: &IslandContext, space: &ActionSpace) {
        if let (Some(plan), Some(last)) = (ctx.probe_plan(), self.members.last_mut()) {
            last.genome = plan_genome(space, plan, &last.genome);
            last.wanted.clear();
        }
    }

    /// Widens the island one step (`widening.rs`) after a generation without any plan, under
    /// scaled effort only.
    fn widen(
        &mut self,
        ctx: &IslandContext,
        bound: u32,
        verdicts: &[Verdict],
        searches: &[LocalResult],
    ) {
        if ctx.config.effort != Effort::Scaled || bound != u32::MAX {
            return;
        }
        let ran: Vec<&LocalResult> = verdicts
            .iter()
            .filter_map(|v| match *v {
                Verdict::Searched(j) => Some(&searches[j]),
                _ => None,
            })
            .collect();
        let budget = self.widening.budget(&ctx.budgets, bound);
        self.widening = self.widening.after(&ran, budget);
    }

    /// The global search: each member is replaced by its offspring with a random partner
    /// (the paper), or by directed variation (see `growth.rs`).
    fn vary(&mut self, ctx: &IslandContext, space: &ActionSpace, m: usize) {
        let p_mut = ctx.config.mutation_probability(m);
        let n = self.members.len();
        let directed = ctx.config.variation == Variation::Directed;
        let solved: Vec<usize> = (0..n)
            .filter(|&i| !self.members[i].fitness.unsolved)
            .collect();
        let offspring: Vec<Member> = (0..n)
            .map(|i| {
                let me = &self.members[i];
                let holds_plan = !me.fitness.unsolved;
                if directed && !holds_plan && !me.wanted.is_empty() {
                    return Member {
                        genome: grown(space, &me.genome, &me.wanted),
                        fitness: me.fitness,
                        wanted: Vec::new(),
                    };
                }
                if directed && holds_plan && i % 2 == 1 && !me.wanted.is_empty() {
                    return Member {
                        genome: around_plan(space, &me.genome, &me.wanted),
                        fitness: me.fitness,
                        wanted: Vec::new(),
                    };
                }
                let j = if directed && holds_plan && solved.len() > 1 {
                    // Another plan-holder, uniformly (`solved` is ascending and holds i).
                    let at = solved.binary_search(&i).expect("i holds a plan");
                    let k = self.rng.gen_range(0..solved.len() - 1);
                    solved[if k >= at { k + 1 } else { k }]
                } else {
                    self.random_partner(i)
                };
                let genome = if directed && holds_plan {
                    space.recombine(
                        &self.members[i].genome,
                        &self.members[j].genome,
                        &self.recorder,
                        p_mut,
                        &mut self.rng,
                        &mut self.scratch.0,
                    )
                } else {
                    space.offspring(
                        &self.members[i].genome,
                        &self.members[j].genome,
                        &self.recorder,
                        p_mut,
                        &mut self.rng,
                        &mut self.scratch.0,
                    )
                };
                Member {
                    genome,
                    fitness: self.members[i].fitness,
                    wanted: Vec::new(),
                }
            })
            .collect();
        self.members = offspring;
    }

    /// A partner for member `i` uniformly among the others (itself in an island of one).
    fn random_partner(&mut self, i: usize) -> usize {
        let n = self.members.len();
        if n > 1 {
            let j = self.rng.gen_range(0..n - 1);
            if j >= i {
                j + 1
            } else {
                j
            }
        } else {
            i
        }
    }
}
