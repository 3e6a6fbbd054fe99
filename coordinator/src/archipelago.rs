//! The cluster's [`Archipelago`]: a job's islands placed on worker processes.
//!
//! Each generation is a barrier. The coordinator sends every worker a `Step` naming its
//! islands with their mail, and waits until every island has reported (`StepDone`, which
//! also carries each island's snapshot after the generation). When a worker is lost before
//! its islands reported, they are restored on the survivors from their last snapshots (or
//! re-seeded, before the first) and the same step is sent again for them: an island's
//! generation is a function of its state and its input, so the run ends exactly as if the
//! worker had lived.
//!
//! Placement: islands go, in id order, to the live worker with the fewest islands per thread
//! (ties to the older worker). Workers left without an island (fewer islands than workers),
//! and free workers that join mid-run, still get the task, and only borrow searches.
//!
//! Within a generation, a worker whose own searches are all started says `Idle`, and the
//! coordinator asks the worker owing most reports to lend it unstarted searches (`Steal`,
//! `Lend`, `Returned`; bookkeeping in [`crate::lending`]). A search's result depends only on
//! its subspace and bound, so this changes when the barrier is reached, not what it
//! produces. A lost thief's searches go back to their owners (`Reclaim`).

use crate::lending::Lending;
use crate::registry::{Outbox, Transport, WorkerEntry};
use crate::state::{JobInput, Shared};
use plahx_core::plahx::{
    Archipelago, GenerationStep, IslandId, IslandReport, Mailbox, OutputSignal, PlahxError,
    SearchJob,
};
use plahx_proto::convert::step_to_wire;
use plahx_proto::v1::{self, coordinator_message::Body};
use prost::Message;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What the cluster did for one job (the `cluster` object of `plan --cluster --json`).
#[derive(Clone, Debug, Default, Serialize)]
pub struct ClusterStats {
    /// Workers that took part in the job: ran islands or borrowed searches (the most at
    /// once).
    pub workers: usize,
    /// Of those, the workers that held islands (the most at once).
    pub workers_with_islands: usize,
    /// Worker name → transport of its generation messages.
    pub transport: BTreeMap<String, String>,
    pub messages_sent: u64,
    pub messages_received: u64,
    pub bytes_sent: u64,
    pub bytes_received: u64,
    /// Generation messages by the channel that carried them: with transport shm, a frame
    /// shared memory refused (too large, queue full) falls back to gRPC.
    pub frames: FrameCounts,
    /// Seconds the driver waited at generation barriers.
    pub barrier_wait_seconds: f64,
    /// Seconds workers reported busy in generations, lent searches included (summed over
    /// workers).
    pub worker_busy_seconds: f64,
    /// Milliseconds from the `StepDone` that carried a cheaper plan reaching the coordinator
    /// to the lowered bound leaving for each other worker (in lockstep, the rest of the
    /// barrier plus the driver's step), one sample per improvement and other worker.
    pub bound_propagation_ms: Vec<f64>,
    pub workers_lost: Vec<String>,
    /// Islands restored on another worker after a loss.
    pub islands_moved: u32,
    /// `Steal` requests sent on behalf of idle workers.
    pub steals: u64,
    /// Searches lent from one worker to another.
    pub searches_lent: u64,
}

/// Generation messages (`Step` sent, `StepDone` received) per channel.
#[derive(Clone, Debug, Default, Serialize)]
pub struct FrameCounts {
    pub steps_shm: u64,
    pub steps_grpc: u64,
    pub done_shm: u64,
    pub done_grpc: u64,
}

impl FrameCounts {
    fn sent(&mut self, via: Transport) {
        match via {
            Transport::Shm => self.steps_shm += 1,
            Transport::Grpc => self.steps_grpc += 1,
        }
    }

    fn received(&mut self, via: Transport) {
        match via {
            Transport::Shm => self.done_shm += 1,
            Transport::Grpc => self.done_grpc += 1,
        }
    }
}

/// A job's islands on the cluster's workers.
pub struct ClusterArchipelago {
    shared: Arc<Shared>,
    job: String,
    inbox: Receiver<JobInput>,
    cancel: Arc<AtomicBool>,
    task_bytes: Arc<Vec<u8>>,
    config_toml: String,
    sizes: Vec<usize>,
    placement: BTreeMap<IslandId, String>,
    /// Workers that were sent the ground task.
    has_task: BTreeSet<String>,
    snapshots: BTreeMap<IslandId, v1::IslandSnapshot>,
    names: BTreeMap<String, String>,
    /// The workers this job may place islands on (claimed for it; grows after a loss).
    allowed: BTreeSet<String>,
    /// The first report of the current generation that claims a plan under the step's
    /// bound: when it arrived, its worker and the claimed cost.
    improvement: Option<(Instant, String, u32)>,
    lending: Lending,
    pub stats: ClusterStats,
}

impl ClusterArchipelago {
    /// Places the islands (sizes by id) on `workers` and sends them out.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        shared: Arc<Shared>,
        job: String,
        inbox: Receiver<JobInput>,
        cancel: Arc<AtomicBool>,
        task_bytes: Vec<u8>,
        config_toml: String,
        sizes: Vec<usize>,
        workers: Vec<String>,
    ) -> Result<ClusterArchipelago, PlahxError> {
        let mut a = ClusterArchipelago {
            shared,
            job,
            inbox,
            cancel,
            task_bytes: Arc::new(task_bytes),
            config_toml,
            sizes,
            placement: BTreeMap::new(),
            has_task: BTreeSet::new(),
            snapshots: BTreeMap::new(),
            names: BTreeMap::new(),
            allowed: workers.into_iter().collect(),
            improvement: None,
            lending: Lending::default(),
            stats: ClusterStats::default(),
        };
        let islands: Vec<IslandId> = (0..a.sizes.len() as IslandId).collect();
        a.place(&islands)?;
        Ok(a)
    }

    /// The live workers this job may use.
    fn live_workers(&self) -> Vec<WorkerEntry> {
        self.shared
            .registry()
            .live()
            .into_iter()
            .filter(|w| self.allowed.contains(&w.id))
            .collect()
    }

    fn outbox(&self, worker: &str) -> Option<Outbox> {
        self.shared
            .registry()
            .get(worker)
            .and_then(|w| w.outbox.clone())
    }

    /// Assigns `islands` to live workers and sends each its share (fresh or restored).
    fn place(&mut self, islands: &[IslandId]) -> Result<(), PlahxError> {
        let workers = self.wait_for_workers()?;
        let mut load: BTreeMap<String, (usize, u32)> = workers
            .iter()
            .map(|w| (w.id.clone(), (0, w.threads)))
            .collect();
        for (&i, w) in &self.placement {
            if let Some(l) = load.get_mut(w) {
                if !islands.contains(&i) {
                    l.0 += 1;
                }
            }
        }
        let mut share: BTreeMap<String, Vec<IslandId>> = BTreeMap::new();
        for &i in islands {
            let target = load
                .iter()
                .min_by(|a, b| {
                    let (la, ta) = *a.1;
                    let (lb, tb) = *b.1;
                    // la/ta < lb/tb without floats; ties to the older worker (BTreeMap order).
                    (la as u64 * tb as u64).cmp(&(lb as u64 * ta as u64))
                })
                .map(|(id, _)| id.clone())
                .expect("at least one live worker");
            load.get_mut(&target).unwrap().0 += 1;
            share.entry(target.clone()).or_default().push(i);
            self.placement.insert(i, target);
        }
        for w in &workers {
            self.names.insert(w.id.clone(), w.name.clone());
            self.stats
                .transport
                .insert(w.name.clone(), w.transport.name().to_string());
        }
        for (worker, ids) in share {
            self.assign(&worker, &ids);
        }
        if self.shared.options.steal {
            // Workers left without islands still get the task: they borrow searches.
            for w in &workers {
                if !self.has_task.contains(&w.id) {
                    self.assign(&w.id, &[]);
                }
            }
        }
        let with_islands = self.placement.values().collect::<BTreeSet<_>>().len();
        self.stats.workers_with_islands = with_islands.max(self.stats.workers_with_islands);
        self.stats.workers = self
            .has_task
            .len()
            .max(with_islands)
            .max(self.stats.workers);
        Ok(())
    }

    /// The job's live workers; when none is left, a free (or else a busy) one is claimed,
    /// waiting up to the coordinator's `worker_wait` for one to join.
    fn wait_for_workers(&mut self) -> Result<Vec<WorkerEntry>, PlahxError> {
        let deadline = Instant::now() + self.shared.options.worker_wait;
        loop {
            let live = self.live_workers();
            if !live.is_empty() {
                return Ok(live);
            }
            if let Some(w) = self.shared.claim_worker(&self.job, true) {
                self.allowed.insert(w);
                continue;
            }
            if Instant::now() >= deadline || self.cancel.load(Ordering::Relaxed) {
                return Err(PlahxError::Transport(format!(
                    "no worker is connected (waited {:.0} s); start one with `plahx worker \
                     --coordinator URL`",
                    self.shared.options.worker_wait.as_secs_f64()
                )));
            }
            // Joins arrive as inbox messages too; sleeping briefly is simpler and enough.
            let _ = self.inbox.recv_timeout(Duration::from_millis(50));
        }
    }

    fn assign(&mut self, worker: &str, islands: &[IslandId]) {
        let Some(outbox) = self.outbox(worker) else {
            return; // lost meanwhile: the loss message will move these islands again
        };
        let first = self.has_task.insert(worker.to_string());
        let (mut fresh, mut restored) = (Vec::new(), Vec::new());
        for &i in islands {
            match self.snapshots.get(&i) {
                Some(s) => restored.push(s.clone()),
                None => fresh.push(v1::FreshIsland {
                    island: i,
                    size: self.sizes[i as usize] as u32,
                }),
            }
        }
        let msg = v1::AssignIslands {
            job_id: self.job.clone(),
            ground_task: if first {
                self.task_bytes.as_ref().clone()
            } else {
                Vec::new()
            },
            config_toml: if first {
                self.config_toml.clone()
            } else {
                String::new()
            },
            fresh,
            restored,
        };
        self.count_sent(msg.encoded_len());
        outbox.control(Body::Assign(msg));
    }

    fn count_sent(&mut self, bytes: usize) {
        self.stats.messages_sent += 1;
        self.stats.bytes_sent += bytes as u64;
    }

    /// Sends `step` for `islands` (all on `worker`) with their part of `mail`.
    fn send_step(
        &mut self,
        worker: &str,
        islands: &[IslandId],
        step: &GenerationStep,
        mail: &Mailbox,
    ) {
        let Some(outbox) = self.outbox(worker) else {
            return;
        };
        let mine: Mailbox = islands
            .iter()
            .filter_map(|i| mail.get(i).map(|m| (*i, m.clone())))
            .collect();
        let wire = step_to_wire(&self.job, step, islands, mine);
        self.count_sent(wire.encoded_len());
        if let Some(via) = outbox.data(Body::Step(wire)) {
            self.stats.frames.sent(via);
        }
    }

    fn islands_of(&self, worker: &str) -> Vec<IslandId> {
        self.placement
            .iter()
            .filter(|(_, w)| w.as_str() == worker)
            .map(|(&i, _)| i)
            .collect()
    }

    /// Moves a lost worker's islands to the survivors; re-sends the step for those still
    /// owing a report.
    fn recover(
        &mut self,
        lost: &str,
        why: &str,
        step: &GenerationStep,
        mail: &Mailbox,
        pending: &BTreeSet<IslandId>,
    ) -> Result<(), PlahxError> {
        let islands = self.islands_of(lost);
        let had_task = self.has_task.remove(lost);
        if !had_task && islands.is_empty() {
            return Ok(()); // not one of this job's workers
        }
        let name = self
            .names
            .get(lost)
            .cloned()
            .unwrap_or_else(|| lost.to_string());
        self.stats.workers_lost.push(name.clone());
        if islands.is_empty() {
            return Ok(()); // a thief: its loans go back to their owners
        }
        self.stats.islands_moved += islands.len() as u32;
        for i in &islands {
            self.placement.remove(i);
        }
        self.place(&islands)?;
        self.shared.emit(
            &self.job,
            v1::job_event::Kind::Worker(v1::WorkerChange {
                worker: name,
                change: "islands_moved".into(),
                detail: format!("{} islands after: {why}", islands.len()),
            }),
        );
        let mut by_worker: BTreeMap<String, Vec<IslandId>> = BTreeMap::new();
        for i in islands.into_iter().filter(|i| pending.contains(i)) {
            by_worker
                .entry(self.placement[&i].clone())
                .or_default()
                .push(i);
        }
        for (w, ids) in by_worker {
            self.send_step(&w, &ids, step, mail);
        }
        Ok(())
    }

    /// Reports of every island as skipped (the job was cancelled mid-generation).
    fn skipped(
        &self,
        step: &GenerationStep,
        have: BTreeMap<IslandId, IslandReport>,
    ) -> Vec<IslandReport> {
        let mut out = have;
        for (i, &size) in self.sizes.iter().enumerate() {
            out.entry(i as IslandId).or_insert_with(|| IslandReport {
                island: i as IslandId,
                generation: step.generation,
                outputs: Vec::new(),
                stats: plahx_core::plahx::GenerationStats {
                    skipped: size as u32,
                    ..Default::default()
                },
            });
        }
        out.into_values().collect()
    }

    /// Remembers the first report of this generation that claims a plan under `bound` (the
    /// driver archives it only if it validates: propagation is counted when a later step
    /// carries a bound at or below the claim).
    fn note_improvement(&mut self, worker: &str, report: &IslandReport, bound: u32) {
        if self.improvement.is_some() {
            return;
        }
        let best = report
            .outputs
            .iter()
            .filter_map(|o| match o {
                OutputSignal::PlanFound { cost, .. } if *cost < bound => Some(*cost),
                _ => None,
            })
            .min();
        if let Some(cost) = best {
            self.improvement = Some((Instant::now(), worker.to_string(), cost));
        }
    }

    /// Takes one worker's `StepDone` into the barrier; false if it was not acceptable.
    fn take_done(
        &mut self,
        worker: &str,
        done: v1::StepDone,
        step: &GenerationStep,
        pending: &mut BTreeSet<IslandId>,
        reports: &mut BTreeMap<IslandId, IslandReport>,
    ) -> bool {
        let generation = step.generation;
        if done.generation != generation {
            tracing::debug!(
                worker,
                got = done.generation,
                generation,
                "stale StepDone ignored"
            );
            return true;
        }
        self.stats.messages_received += 1;
        self.stats.bytes_received += done.encoded_len() as u64;
        self.stats.worker_busy_seconds += done.busy_seconds.max(0.0);
        for r in done.reports {
            let island = r.island;
            if self.placement.get(&island).map(String::as_str) != Some(worker)
                || !pending.contains(&island)
            {
                tracing::warn!(
                    worker,
                    island,
                    "report for an island this worker does not run; ignored"
                );
                continue;
            }
            match IslandReport::try_from(r) {
                Ok(r) if r.generation == generation => {
                    self.note_improvement(worker, &r, step.bound);
                    pending.remove(&island);
                    reports.insert(island, r);
                }
                Ok(_) => {
                    tracing::warn!(worker, island, "report of another generation; rejected");
                    return false;
                }
                Err(e) => {
                    tracing::warn!(worker, island, "malformed report rejected: {e}");
                    return false;
                }
            }
        }
        for s in done.snapshots {
            if self.placement.get(&s.island).map(String::as_str) == Some(worker) {
                self.snapshots.insert(s.island, s);
            }
        }
        true
    }
}

/// Search lending (see the module header).
impl ClusterArchipelago {
    /// Asks a busier worker to lend idle `thief` some of its unstarted searches.
    fn steal_for(&mut self, thief: &str, step: &GenerationStep, pending: &BTreeSet<IslandId>) {
        if !self.shared.options.steal || !self.has_task.contains(thief) {
            return;
        }
        let mut owing: BTreeMap<String, usize> = BTreeMap::new();
        for i in pending {
            if let Some(w) = self.placement.get(i) {
                *owing.entry(w.clone()).or_default() += 1;
            }
        }
        let Some(victim) = self.lending.ask(thief, &owing) else {
            return;
        };
        let steal = v1::Steal {
            job_id: self.job.clone(),
            generation: step.generation,
            thief: thief.to_string(),
        };
        match self.outbox(&victim) {
            Some(o) => {
                self.count_sent(steal.encoded_len());
                self.stats.steals += 1;
                o.data(Body::Steal(steal));
            }
            None => self.lending.answered(&victim, thief, true),
        }
    }

    /// Forwards `owner`'s answer to the thief it was asked for; an empty answer sends the
    /// thief's ask elsewhere.
    fn forward_lend(
        &mut self,
        owner: &str,
        mut lend: v1::Lend,
        step: &GenerationStep,
        pending: &BTreeSet<IslandId>,
    ) {
        if lend.generation != step.generation {
            return;
        }
        self.stats.messages_received += 1;
        self.stats.bytes_received += lend.encoded_len() as u64;
        let thief = lend.thief.clone();
        let asked = self.lending.was_asked(owner, &thief);
        let count = match postcard::from_bytes::<Vec<SearchJob>>(&lend.searches) {
            _ if lend.searches.is_empty() => 0,
            Ok(searches) => searches.len(),
            Err(e) => {
                tracing::warn!(owner, "undecodable lent searches: {e}");
                usize::MAX
            }
        };
        self.lending.answered(owner, &thief, count == 0);
        if count == 0 {
            return self.steal_for(&thief, step, pending);
        }
        let thief_outbox = self.outbox(&thief).filter(|_| asked && count != usize::MAX);
        match thief_outbox {
            Some(o) => {
                lend.owner = owner.to_string();
                self.count_sent(lend.encoded_len());
                self.stats.searches_lent += count as u64;
                self.lending.lent(&thief);
                o.data(Body::Lend(lend));
            }
            // The owner holds them as lent: it must run them itself.
            None => self.send_reclaim(owner, &thief, step),
        }
    }

    /// Forwards results of lent searches from `thief` to their owner.
    fn forward_returned(&mut self, thief: &str, mut returned: v1::Returned) {
        self.stats.messages_received += 1;
        self.stats.bytes_received += returned.encoded_len() as u64;
        self.stats.worker_busy_seconds += returned.busy_seconds.max(0.0);
        self.lending.returned(thief);
        if !self.placement.values().any(|w| *w == returned.owner) {
            return;
        }
        if let Some(o) = self.outbox(&returned.owner) {
            returned.thief = thief.to_string();
            self.count_sent(returned.encoded_len());
            o.data(Body::Returned(returned));
        }
    }

    /// A worker joined mid-run: while no other job waits for one, a free worker joins this
    /// job as a borrower of searches, at once.
    fn enlist(&mut self, step: &GenerationStep, pending: &BTreeSet<IslandId>) {
        if !self.shared.options.steal || self.shared.has_queued() {
            return;
        }
        let Some(worker) = self.shared.claim_worker(&self.job, false) else {
            return;
        };
        self.allowed.insert(worker.clone());
        if let Some(w) = self.shared.registry().get(&worker) {
            self.names.insert(w.id.clone(), w.name.clone());
            self.stats
                .transport
                .insert(w.name.clone(), w.transport.name().to_string());
        }
        self.assign(&worker, &[]);
        self.stats.workers = self.stats.workers.max(self.has_task.len());
        self.steal_for(&worker, step, pending);
    }

    fn send_reclaim(&mut self, owner: &str, thief: &str, step: &GenerationStep) {
        if let Some(o) = self.outbox(owner) {
            let reclaim = v1::Reclaim {
                job_id: self.job.clone(),
                generation: step.generation,
                thief: thief.to_string(),
            };
            self.count_sent(reclaim.encoded_len());
            o.data(Body::Reclaim(reclaim));
        }
    }

    /// After `lost` is gone: every other worker takes back what it lent it, and thieves that
    /// waited on its answer ask elsewhere.
    fn lending_lost(&mut self, lost: &str, step: &GenerationStep, pending: &BTreeSet<IslandId>) {
        let owners: BTreeSet<String> = self
            .placement
            .values()
            .filter(|w| w.as_str() != lost)
            .cloned()
            .collect();
        for owner in owners {
            self.send_reclaim(&owner, lost, step);
        }
        for thief in self.lending.lost(lost) {
            self.steal_for(&thief, step, pending);
        }
    }
}

impl Archipelago for ClusterArchipelago {
    fn island_ids(&self) -> Vec<IslandId> {
        (0..self.sizes.len() as IslandId).collect()
    }

    fn evolve(
        &mut self,
        step: &GenerationStep,
        mail: Mailbox,
    ) -> Result<Vec<IslandReport>, PlahxError> {
        let mut by_worker: BTreeMap<String, Vec<IslandId>> = BTreeMap::new();
        for (&i, w) in &self.placement {
            by_worker.entry(w.clone()).or_default().push(i);
        }
        let improvement = self.improvement.take();
        for thief in self.lending.reset() {
            let name = self.names.get(&thief).unwrap_or(&thief);
            tracing::warn!(worker = %name, "kept lent searches past the barrier: no more loans for it in this job");
        }
        for (w, ids) in &by_worker {
            self.send_step(w, ids, step, &mail);
            if let Some((arrived, finder, cost)) = &improvement {
                if w != finder && step.bound <= *cost {
                    let ms = arrived.elapsed().as_secs_f64() * 1e3;
                    self.stats.bound_propagation_ms.push(ms);
                }
            }
        }
        let mut pending: BTreeSet<IslandId> = self.island_ids().into_iter().collect();
        let mut reports: BTreeMap<IslandId, IslandReport> = BTreeMap::new();
        let waited = Instant::now();
        let islandless: Vec<String> = self
            .has_task
            .iter()
            .filter(|w| !by_worker.contains_key(*w))
            .cloned()
            .collect();
        for w in islandless {
            self.steal_for(&w, step, &pending);
        }
        while !pending.is_empty() {
            if self.cancel.load(Ordering::Relaxed) {
                self.stats.barrier_wait_seconds += waited.elapsed().as_secs_f64();
                return Ok(self.skipped(step, reports));
            }
            let input = match self.inbox.recv_timeout(Duration::from_millis(100)) {
                Ok(i) => i,
                Err(RecvTimeoutError::Timeout) => continue,
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(PlahxError::Transport(
                        "the coordinator is shutting down".into(),
                    ))
                }
            };
            match input {
                JobInput::StepDone { worker, done, via } => {
                    self.stats.frames.received(via);
                    if !self.take_done(&worker, done, step, &mut pending, &mut reports) {
                        // A worker that sends garbage is not trusted with islands any more.
                        self.shared.worker_lost(&worker, "sent a malformed report");
                    }
                }
                JobInput::WorkerLost { worker, why } => {
                    self.recover(&worker, &why, step, &mail, &pending)?;
                    self.lending_lost(&worker, step, &pending);
                }
                JobInput::Idle { worker, idle } => {
                    if idle.generation == step.generation {
                        self.steal_for(&worker, step, &pending);
                    }
                }
                JobInput::Lend { worker, lend } => self.forward_lend(&worker, lend, step, &pending),
                JobInput::Returned { worker, returned } => self.forward_returned(&worker, returned),
                JobInput::WorkerJoined { .. } => self.enlist(step, &pending),
                JobInput::JobDone { .. } | JobInput::JobFailed { .. } => {}
            }
        }
        self.stats.barrier_wait_seconds += waited.elapsed().as_secs_f64();
        Ok(reports.into_values().collect())
    }
}

impl Drop for ClusterArchipelago {
    /// Workers drop the job's islands when it ends, however it ends.
    fn drop(&mut self) {
        for w in self.has_task.clone() {
            if let Some(o) = self.outbox(&w) {
                o.control(Body::EndJob(v1::EndJob {
                    job_id: self.job.clone(),
                }));
            }
        }
    }
}
