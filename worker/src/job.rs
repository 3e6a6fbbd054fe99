//! A job's islands on this worker: one thread owns the ground task, the islands and a rayon
//! pool, and runs each `Step` the coordinator sends, answering with reports and snapshots.
//!
//! Steps may overtake the assignment of the islands they name (shared memory and gRPC are
//! separate pipes): a step waits until every island it names is here.
//!
//! A step's local searches are queued ([`Lender`]) and run by the pool in order. When the
//! coordinator asks on behalf of an idle worker, the session lends the back of the queue;
//! the step closes once every result is in, its own and the returned ones. Between steps,
//! and while its lent searches are out, the job thread runs searches lent to it.

use crate::lending::{self, Lender, Slot};
use plahx_core::ground::GroundTask;
use plahx_core::plahx::{
    Island, IslandContext, IslandId, IslandReport, LocalResult, OpenGeneration, PlahxConfig,
    SearchJob, SearchOutcome,
};
use plahx_proto::convert::step_from_wire;
use plahx_proto::v1::{self, worker_message::Body as W};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What the network side tells a job thread.
pub enum JobCommand {
    Assign(v1::AssignIslands),
    Step(v1::Step),
    /// Searches another worker lent this one.
    Borrowed(v1::Lend),
    /// Results of searches this worker lent.
    Returned(v1::Returned),
    /// A thief was lost: run what it borrowed here.
    Reclaim(v1::Reclaim),
    End,
}

/// Where a job thread's messages go: generation answers over the data transport, failures
/// over gRPC.
#[derive(Clone)]
pub struct JobOut {
    pub data: Arc<dyn Fn(v1::WorkerMessage) + Send + Sync>,
    pub control: Arc<dyn Fn(v1::WorkerMessage) + Send + Sync>,
}

fn message(body: W) -> v1::WorkerMessage {
    v1::WorkerMessage { body: Some(body) }
}

/// What a job thread works with.
struct Env<'c, 't> {
    job: String,
    ctx: &'c IslandContext<'t>,
    pool: rayon::ThreadPool,
    out: JobOut,
    lender: Arc<Lender>,
}

/// Why a step did not finish.
enum StepEnd {
    /// The job ended meanwhile (`End`, or the session went away).
    JobEnded,
    Failed(String),
}

/// Runs a spread job until `End` or the channel closes.
pub fn run(
    first: v1::AssignIslands,
    commands: Receiver<JobCommand>,
    out: JobOut,
    threads: usize,
    cancel: Arc<AtomicBool>,
    lender: Arc<Lender>,
) {
    let job = first.job_id.clone();
    let fail = |reason: String| {
        tracing::error!(%job, "{reason}");
        (out.control)(message(W::JobFailed(v1::JobFailed {
            job_id: job.clone(),
            reason,
        })));
    };
    let task: GroundTask = match postcard::from_bytes(&first.ground_task) {
        Ok(t) => t,
        Err(e) => return fail(format!("the ground task does not decode: {e}")),
    };
    let mut config = match PlahxConfig::from_toml(&first.config_toml) {
        Ok(c) => c,
        Err(e) => return fail(format!("the configuration does not read: {e}")),
    };
    // The worker's own thread count; it does not change results (see DESIGN.md).
    config.threads = threads.max(1);
    let mut ctx = IslandContext::new(&task, &config).with_cancel(cancel);
    ctx.parallel = threads > 1;
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
    {
        Ok(p) => p,
        Err(e) => return fail(format!("cannot start {threads} threads: {e}")),
    };
    let mut islands: BTreeMap<IslandId, Island> = BTreeMap::new();
    if let Err(e) = adopt(&mut islands, first, &ctx) {
        return fail(e);
    }
    let env = Env {
        job: job.clone(),
        ctx: &ctx,
        pool,
        out: out.clone(),
        lender,
    };
    let mut held: Vec<v1::Step> = Vec::new();
    while let Ok(cmd) = commands.recv() {
        match cmd {
            JobCommand::Assign(a) => {
                if let Err(e) = adopt(&mut islands, a, &ctx) {
                    return fail(e);
                }
            }
            JobCommand::Step(s) => held.push(s),
            JobCommand::Borrowed(lend) => {
                let generation = lend.generation;
                env.serve(lend);
                env.idle(generation);
            }
            JobCommand::Returned(_) | JobCommand::Reclaim(_) => {} // of a step already closed
            JobCommand::End => return,
        }
        while let Some(at) = held
            .iter()
            .position(|s| s.islands.iter().all(|i| islands.contains_key(i)))
        {
            let step = held.remove(at);
            let generation = step.generation;
            match env.run_step(&mut islands, step, &commands, &mut held) {
                Ok(done) => (out.data)(message(W::StepDone(done))),
                Err(StepEnd::JobEnded) => return,
                Err(StepEnd::Failed(e)) => return fail(e),
            }
            // Done early: this worker can take searches off a busier one.
            env.idle(generation);
        }
    }
}

/// Takes in fresh and restored islands.
fn adopt(
    islands: &mut BTreeMap<IslandId, Island>,
    a: v1::AssignIslands,
    ctx: &IslandContext,
) -> Result<(), String> {
    for f in a.fresh {
        islands.insert(f.island, Island::new(f.island, f.size as usize, ctx));
    }
    for s in a.restored {
        let island = Island::restore(&s.state, ctx).map_err(|e| e.to_string())?;
        if island.id != s.island {
            return Err(format!(
                "snapshot of island {} claims to be island {}",
                s.island, island.id
            ));
        }
        islands.insert(s.island, island);
    }
    Ok(())
}

/// The islands of one step between `open` and `close`, with the results gathered so far.
struct OpenStep {
    generations: Vec<(IslandId, OpenGeneration)>,
    results: Vec<Vec<Option<LocalResult>>>,
    settled: Vec<Vec<bool>>,
    remaining: usize,
}

impl OpenStep {
    fn settle(&mut self, ctx: &IslandContext, (k, j): Slot, result: Option<LocalResult>) {
        if self.settled[k][j] {
            return;
        }
        if let Some(r) = &result {
            self.generations[k].1.note(ctx, j, r);
        }
        self.settled[k][j] = true;
        self.results[k][j] = result;
        self.remaining -= 1;
    }
}

impl Env<'_, '_> {
    fn send(&self, body: W) {
        (self.out.data)(message(body))
    }

    /// Tells the coordinator this worker has nothing left to start in `generation`.
    fn idle(&self, generation: u32) {
        self.send(W::Idle(v1::Idle {
            job_id: self.job.clone(),
            generation,
        }));
    }

    /// Runs one step: opens its islands' generations, runs their searches here (lending
    /// some when asked) until every result is in, and closes them.
    fn run_step(
        &self,
        islands: &mut BTreeMap<IslandId, Island>,
        step: v1::Step,
        commands: &Receiver<JobCommand>,
        held: &mut Vec<v1::Step>,
    ) -> Result<v1::StepDone, StepEnd> {
        let started = Instant::now();
        let ctx = self.ctx;
        let (gs, mut mail) =
            step_from_wire(&step).map_err(|e| StepEnd::Failed(format!("malformed step: {e}")))?;
        let generations: Vec<(IslandId, OpenGeneration)> = islands
            .iter_mut()
            .filter(|(id, _)| step.islands.contains(id))
            .map(|(&id, isl)| (id, isl.open(ctx, &gs, mail.remove(&id).unwrap_or_default())))
            .collect();
        let searches: Vec<(Slot, SearchJob)> = generations
            .iter()
            .enumerate()
            .flat_map(|(k, (_, g))| {
                g.jobs()
                    .iter()
                    .enumerate()
                    .map(move |(j, s)| ((k, j), s.clone()))
            })
            .collect();
        let mut open = OpenStep {
            results: generations
                .iter()
                .map(|(_, g)| vec![None; g.jobs().len()])
                .collect(),
            settled: generations
                .iter()
                .map(|(_, g)| vec![false; g.jobs().len()])
                .collect(),
            remaining: searches.len(),
            generations,
        };
        let deadline = gs.time_left.map(|t| Instant::now() + t);
        for (generation, thief) in self.lender.open(gs.generation, searches, deadline) {
            if let Some(loan) = self.lender.lend(generation, &thief) {
                (self.out.data)(lending::lend_message(&self.job, generation, &thief, loan));
            }
        }
        let waited = self.gather(&mut open, gs.generation, islands, commands, held);
        self.lender.close();
        let waited = waited?;
        let reports: Vec<IslandReport> = open
            .generations
            .into_iter()
            .zip(open.results)
            .map(|((id, g), results)| {
                let island = islands.get_mut(&id).expect("open islands stay");
                island.close(ctx, g, results)
            })
            .collect();
        let snapshots = step
            .islands
            .iter()
            .filter_map(|i| islands.get(i))
            .map(|isl| v1::IslandSnapshot {
                island: isl.id,
                generation: gs.generation,
                state: isl.snapshot(),
            })
            .collect();
        Ok(v1::StepDone {
            job_id: step.job_id,
            generation: gs.generation,
            reports: reports.into_iter().map(Into::into).collect(),
            snapshots,
            busy_seconds: started.elapsed().saturating_sub(waited).as_secs_f64(),
        })
    }

    /// Runs the step's searches until every result is in: its own on the pool, then, while
    /// lent ones are out, whatever the coordinator sends (results, borrowed searches). Gives
    /// the time spent waiting for it.
    fn gather(
        &self,
        open: &mut OpenStep,
        generation: u32,
        islands: &mut BTreeMap<IslandId, Island>,
        commands: &Receiver<JobCommand>,
        held: &mut Vec<v1::Step>,
    ) -> Result<Duration, StepEnd> {
        let began = Instant::now();
        let mut announced = false;
        let mut waited = Duration::ZERO;
        // When the searches still lent out are taken back and run here.
        let mut give_up: Option<Instant> = None;
        loop {
            for (slot, result) in self.pool.install(|| self.drain(&open.generations)) {
                open.settle(self.ctx, slot, result);
            }
            if open.remaining == 0 {
                return Ok(waited);
            }
            if !announced {
                self.idle(generation);
                announced = true;
            }
            let due =
                *give_up.get_or_insert_with(|| Instant::now() + loan_patience(began.elapsed()));
            let wait = Instant::now();
            let command = commands.recv_timeout(due.saturating_duration_since(wait));
            waited += wait.elapsed();
            let command = match command {
                Err(RecvTimeoutError::Timeout) => {
                    let n = self.lender.reclaim_all();
                    if n > 0 {
                        tracing::warn!("{n} lent searches not back in time: run here");
                    }
                    give_up = None;
                    continue;
                }
                received => received.ok(),
            };
            match command {
                Some(JobCommand::Returned(r)) if r.generation == generation => {
                    self.take_returned(open, r)
                }
                Some(JobCommand::Returned(_)) => {}
                Some(JobCommand::Reclaim(r)) => {
                    let n = self.lender.reclaim(&r.thief);
                    if n > 0 {
                        tracing::info!(thief = %r.thief, "{n} searches lent to a lost worker run here");
                    }
                }
                Some(JobCommand::Borrowed(lend)) => {
                    self.serve(lend);
                    announced = false;
                }
                Some(JobCommand::Step(s)) => held.push(s),
                Some(JobCommand::Assign(a)) => {
                    adopt(islands, a, self.ctx).map_err(StepEnd::Failed)?
                }
                Some(JobCommand::End) | None => return Err(StepEnd::JobEnded),
            }
        }
    }

    /// Runs unstarted searches of the open step on every pool thread until none is left.
    fn drain(
        &self,
        generations: &[(IslandId, OpenGeneration)],
    ) -> Vec<(Slot, Option<LocalResult>)> {
        let ctx = self.ctx;
        (0..rayon::current_num_threads())
            .into_par_iter()
            .map_init(
                || ctx.workspace(),
                |growth, _| {
                    let mut ran = Vec::new();
                    while let Some((k, j)) = self.lender.next() {
                        ran.push(((k, j), generations[k].1.search(ctx, j, growth)));
                    }
                    ran
                },
            )
            .flatten()
            .collect()
    }

    /// Settles the lent searches whose results came back.
    fn take_returned(&self, open: &mut OpenStep, r: v1::Returned) {
        let outcomes: Vec<SearchOutcome> = match postcard::from_bytes(&r.results) {
            Ok(o) => o,
            Err(e) => {
                // The lent searches stay lent; a lost thief's are reclaimed.
                tracing::warn!(thief = %r.thief, "undecodable returned searches: {e}");
                return;
            }
        };
        let keys: Vec<(IslandId, u32)> = outcomes.iter().map(|o| (o.island, o.index)).collect();
        let slots = self.lender.returned(r.generation, &keys);
        for (outcome, slot) in outcomes.into_iter().zip(slots) {
            if let Some(slot) = slot {
                open.settle(self.ctx, slot, outcome.result);
            }
        }
    }

    /// Runs searches another worker lent this one, and sends their results back.
    fn serve(&self, lend: v1::Lend) {
        let started = Instant::now();
        let searches: Vec<SearchJob> = match postcard::from_bytes(&lend.searches) {
            Ok(s) => s,
            Err(e) => return tracing::warn!(owner = %lend.owner, "undecodable lent searches: {e}"),
        };
        let ctx = self.ctx;
        let actions = ctx.task.actions.len();
        let deadline = lend
            .time_left_ms
            .map(|ms| Instant::now() + Duration::from_millis(ms));
        let outcomes: Vec<SearchOutcome> = self.pool.install(|| {
            searches
                .par_iter()
                .filter(|s| s.subspace.iter().all(|&a| (a as usize) < actions))
                .map_init(
                    || ctx.workspace(),
                    |growth, s| SearchOutcome {
                        island: s.island,
                        generation: s.generation,
                        index: s.index,
                        result: (!ctx.stopping(deadline)).then(|| s.run(ctx, deadline, growth)),
                    },
                )
                .collect()
        });
        self.send(W::Returned(v1::Returned {
            job_id: self.job.clone(),
            generation: lend.generation,
            owner: lend.owner,
            thief: String::new(),
            results: postcard::to_allocvec(&outcomes).expect("outcomes serialise"),
            busy_seconds: started.elapsed().as_secs_f64(),
        }));
    }
}

/// How long an owner waits for searches it lent once its own are done, given how long its own
/// took: a thief is never trusted to return them (it may hold them while it heartbeats), and
/// the results do not depend on who runs a search, so the owner then runs them itself. Four
/// times its own share is far beyond what an honest thief on a comparable core needs.
fn loan_patience(own: Duration) -> Duration {
    (own * 4).max(Duration::from_secs(1))
}

/// Runs a whole job (`RunJob`): ground, plan and validate here; the report as JSON.
pub fn run_whole(
    spec: v1::JobSpec,
    threads: usize,
    cancel: Arc<AtomicBool>,
) -> Result<String, String> {
    use plahx_core::pddl::{parse_task, SourceFile};
    use plahx_core::plahx::RunLimits;
    use plahx_core::planner::{plahx_and_validate, search_and_validate, Algorithm};
    use plahx_core::search::{Limits, SearchOptions};
    if crate::fast_downward::configuration(&spec.planner).is_some() {
        return crate::fast_downward::run_job(&spec, &cancel);
    }
    let started = Instant::now();
    let d = SourceFile::new(spec.domain_name.clone(), spec.domain_pddl.clone());
    let p = SourceFile::new(spec.problem_name.clone(), spec.problem_pddl.clone());
    let (lifted, _) = parse_task(&d, &p).map_err(|e| e.to_string())?;
    let task = plahx_core::ground::ground_with(
        &lifted,
        &plahx_core::ground::GroundOptions {
            mutex_pruning: !spec.no_mutex_pruning,
            ..Default::default()
        },
    );
    let time = spec.time_limit_s.map(Duration::from_secs_f64);
    let report = if spec.planner == "plahx" {
        let mut config = PlahxConfig::from_toml(&spec.config_toml).map_err(|e| e.to_string())?;
        config.threads = threads.max(1);
        let limits = RunLimits {
            time,
            cancel: Some(cancel),
        };
        plahx_and_validate(&lifted, &task, &config, &limits, started).map_err(|e| e.to_string())?
    } else {
        let algorithm: Algorithm = spec.planner.parse()?;
        let heuristic = if spec.heuristic.is_empty() {
            "ff"
        } else {
            &spec.heuristic
        };
        let options = SearchOptions {
            limits: Limits {
                time,
                expansions: spec.node_limit,
                memory_bytes: spec.memory_limit_mib.map(|m| (m as usize) << 20),
            },
            cancel: Some(cancel),
            preferred_operators: algorithm == Algorithm::Gbfs,
            ..SearchOptions::default()
        };
        search_and_validate(
            &lifted,
            &task,
            algorithm,
            heuristic.parse()?,
            &options,
            started,
        )
    };
    serde_json::to_string(&report).map_err(|e| e.to_string())
}
