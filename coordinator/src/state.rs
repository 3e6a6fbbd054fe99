//! What the coordinator's tasks share: its options, the worker registry, the running jobs'
//! inboxes, the event bus and the journal.
//!
//! Network tasks (tokio) and job drivers (blocking threads) meet here: a worker's message is
//! routed by job id into that job's inbox (a std channel the driver blocks on), and a lost
//! worker is announced to every running job.

use crate::journal::Journal;
use crate::options::CoordinatorOptions;
use crate::registry::Registry;
use plahx_proto::v1;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;
use tokio::sync::broadcast;

/// What a job's driver hears from the network.
#[derive(Debug)]
pub enum JobInput {
    StepDone {
        worker: String,
        done: v1::StepDone,
        /// The channel it came over.
        via: crate::registry::Transport,
    },
    JobDone {
        worker: String,
        done: v1::JobDone,
    },
    JobFailed {
        worker: String,
        failed: v1::JobFailed,
    },
    WorkerLost {
        worker: String,
        why: String,
    },
    WorkerJoined {
        worker: String,
    },
    /// Search lending within a generation (see `archipelago.rs`).
    Idle {
        worker: String,
        idle: v1::Idle,
    },
    Lend {
        worker: String,
        lend: v1::Lend,
    },
    Returned {
        worker: String,
        returned: v1::Returned,
    },
}

/// Where a job is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Queued,
    Running,
}

/// A job the coordinator holds (queued or running; finished jobs live in the journal and in
/// their watchers' last value).
pub struct JobSlot {
    pub spec: v1::JobSpec,
    pub phase: Phase,
    /// The driver's inbox, once it runs.
    pub inbox: Option<Sender<JobInput>>,
    pub cancel: Arc<AtomicBool>,
    /// The outcome, published once when the job ends.
    pub outcome: tokio::sync::watch::Sender<Option<crate::journal::JobOutcome>>,
    pub queued_at: Instant,
}

pub struct Shared {
    pub options: CoordinatorOptions,
    registry: Mutex<Registry>,
    jobs: Mutex<BTreeMap<String, JobSlot>>,
    /// Queued job ids, oldest first.
    queue: Mutex<std::collections::VecDeque<String>>,
    /// Wakes the scheduler (a job queued, a worker freed or joined).
    pub wake: tokio::sync::Notify,
    pub events: broadcast::Sender<v1::JobEvent>,
    pub journal: Option<Mutex<Journal>>,
    pub started: Instant,
    /// Jobs finished since this coordinator started.
    pub finished: std::sync::atomic::AtomicU32,
    /// This cluster's iceoryx2 prefix and limits; `None`: shared memory is off.
    pub shm: Option<plahx_proto::shm::ShmConfig>,
    /// Tasks in words being translated and planned, and their translator.
    pub solves: crate::solve::Solves,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panicking holder leaves the data consistent enough for the coordinator to go on
    // (every critical section is a few map operations).
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Shared {
    pub fn new(
        options: CoordinatorOptions,
        journal: Option<Journal>,
        shm: Option<plahx_proto::shm::ShmConfig>,
    ) -> Shared {
        Shared {
            options,
            registry: Mutex::new(Registry::default()),
            jobs: Mutex::new(BTreeMap::new()),
            queue: Mutex::new(Default::default()),
            wake: tokio::sync::Notify::new(),
            events: broadcast::channel(4096).0,
            journal: journal.map(Mutex::new),
            started: Instant::now(),
            finished: Default::default(),
            shm,
            solves: Default::default(),
        }
    }

    pub fn registry(&self) -> MutexGuard<'_, Registry> {
        lock(&self.registry)
    }

    pub fn journal(&self) -> Option<MutexGuard<'_, Journal>> {
        self.journal.as_ref().map(lock)
    }

    /// The journaled outcome of job `id`, if it finished before (this life or an earlier one).
    pub fn finished(&self, id: &str) -> Option<crate::journal::JobOutcome> {
        self.journal().and_then(|j| j.finished(id).cloned())
    }

    /// Queues a job, or attaches to the one with this id; the receiver sees its outcome.
    pub fn submit(
        &self,
        id: &str,
        spec: v1::JobSpec,
        journal: bool,
    ) -> tokio::sync::watch::Receiver<Option<crate::journal::JobOutcome>> {
        let mut jobs = lock(&self.jobs);
        if let Some(slot) = jobs.get(id) {
            return slot.outcome.subscribe();
        }
        if journal {
            if let Some(mut j) = self.journal() {
                j.submitted(id, (&spec).into());
            }
        }
        let (outcome, rx) = tokio::sync::watch::channel(None);
        jobs.insert(
            id.to_string(),
            JobSlot {
                spec,
                phase: Phase::Queued,
                inbox: None,
                cancel: Arc::new(AtomicBool::new(false)),
                outcome,
                queued_at: Instant::now(),
            },
        );
        lock(&self.queue).push_back(id.to_string());
        drop(jobs);
        self.wake.notify_one();
        rx
    }

    /// The oldest queued job, marked running with a fresh inbox: (id, spec, inbox, cancel).
    #[allow(clippy::type_complexity)]
    pub fn start_next(
        &self,
    ) -> Option<(
        String,
        v1::JobSpec,
        std::sync::mpsc::Receiver<JobInput>,
        Arc<AtomicBool>,
    )> {
        let mut jobs = lock(&self.jobs);
        let id = lock(&self.queue).pop_front()?;
        let slot = jobs.get_mut(&id)?;
        let (tx, rx) = std::sync::mpsc::channel();
        slot.phase = Phase::Running;
        slot.inbox = Some(tx);
        Some((id, slot.spec.clone(), rx, slot.cancel.clone()))
    }

    /// Records a job's end: journal, watchers, workers back to the pool.
    pub fn finish_job(&self, id: &str, outcome: crate::journal::JobOutcome) {
        let slot = lock(&self.jobs).remove(id);
        self.registry().release(id);
        let cancelled = slot
            .as_ref()
            .is_some_and(|s| s.cancel.load(Ordering::SeqCst));
        // A cancelled job, or one that failed for want of resources, did not finish: running
        // it again must run it.
        if !cancelled && outcome.error_class != "resource" {
            if let Some(mut j) = self.journal() {
                j.finish(id, outcome.clone());
            }
        }
        self.finished.fetch_add(1, Ordering::Relaxed);
        self.announce_end(id, &outcome);
        if let Some(slot) = slot {
            let _ = slot.outcome.send(Some(outcome));
        }
        self.wake.notify_one();
    }

    pub fn running_jobs(&self) -> usize {
        lock(&self.jobs)
            .values()
            .filter(|s| s.phase == Phase::Running)
            .count()
    }

    pub fn queued_jobs(&self) -> usize {
        lock(&self.queue).len()
    }

    pub fn has_queued(&self) -> bool {
        !lock(&self.queue).is_empty()
    }

    /// Queued jobs that have waited longer than `patience`.
    pub fn waiting_longer_than(&self, patience: std::time::Duration) -> Vec<String> {
        let jobs = lock(&self.jobs);
        lock(&self.queue)
            .iter()
            .filter(|id| {
                jobs.get(*id)
                    .is_some_and(|s| s.queued_at.elapsed() > patience)
            })
            .cloned()
            .collect()
    }

    /// Ends a queued job without running it.
    pub fn fail_queued(&self, id: &str, outcome: crate::journal::JobOutcome) {
        lock(&self.queue).retain(|q| q != id);
        if let Some(slot) = lock(&self.jobs).remove(id) {
            let _ = slot.outcome.send(Some(outcome));
        }
    }

    /// Watchers (gRPC `Watch`, zenoh) see the end of a job or solve.
    pub fn announce_end(&self, id: &str, outcome: &crate::journal::JobOutcome) {
        let mut ended = crate::service::result_event(id, outcome);
        ended.seconds = self.started.elapsed().as_secs_f64();
        let _ = self.events.send(ended);
    }

    /// Asks a running job to stop; false if there is no such job.
    pub fn cancel_job(&self, id: &str) -> bool {
        let mut jobs = lock(&self.jobs);
        let Some(slot) = jobs.get(id) else {
            return false;
        };
        slot.cancel.store(true, Ordering::SeqCst);
        if slot.phase == Phase::Queued {
            // Never started: it ends here.
            lock(&self.queue).retain(|q| q != id);
            let slot = jobs.remove(id).expect("present");
            let _ = slot.outcome.send(Some(crate::journal::JobOutcome {
                report_json: String::new(),
                error: "cancelled before it started".into(),
                error_class: "cancelled".into(),
            }));
        }
        true
    }

    /// Delivers a worker's message to the job it belongs to. Messages for unknown jobs are
    /// dropped and logged (a job that ended, or a confused peer).
    pub fn route(&self, job: &str, input: JobInput) {
        let jobs = lock(&self.jobs);
        match jobs.get(job).and_then(|s| s.inbox.as_ref()) {
            Some(inbox) => {
                let _ = inbox.send(input);
            }
            None => tracing::debug!(job, "message for a job that is not running; dropped"),
        }
    }

    /// Removes a worker and tells every running job; idempotent.
    pub fn worker_lost(&self, id: &str, why: &str) {
        let Some(w) = self.registry().remove(id) else {
            return;
        };
        if why == "it left" {
            tracing::info!(worker = id, name = %w.name, "worker left");
        } else {
            tracing::warn!(worker = id, name = %w.name, "worker lost: {why}");
        }
        if let Some(o) = w.outbox.as_ref().filter(|_| why != "it left") {
            o.control(v1::coordinator_message::Body::Shutdown(v1::Shutdown {
                reason: format!("declared lost: {why}"),
            }));
        }
        for inbox in lock(&self.jobs).values().filter_map(|s| s.inbox.as_ref()) {
            let _ = inbox.send(JobInput::WorkerLost {
                worker: id.to_string(),
                why: why.to_string(),
            });
        }
        self.emit_worker(&w.name, "lost", why);
        self.wake.notify_one();
    }

    /// A free live worker for `job` (claimed), or, when none is free and `borrow`, the live
    /// worker holding the fewest jobs.
    pub fn claim_worker(&self, job: &str, borrow: bool) -> Option<String> {
        let mut reg = self.registry();
        let id = match reg.free().into_iter().next() {
            Some(w) => w.id,
            None if borrow => reg.live().into_iter().min_by_key(|w| w.jobs.len())?.id,
            None => return None,
        };
        reg.claim(&id, job);
        Some(id)
    }

    /// Tells every running job that a worker is ready (it may take islands of a lost one).
    pub fn worker_ready(&self, id: &str) {
        let name = self
            .registry()
            .get(id)
            .map(|w| w.name.clone())
            .unwrap_or_default();
        for inbox in lock(&self.jobs).values().filter_map(|s| s.inbox.as_ref()) {
            let _ = inbox.send(JobInput::WorkerJoined {
                worker: id.to_string(),
            });
        }
        self.emit_worker(&name, "joined", id);
        self.wake.notify_one();
    }

    pub fn emit(&self, job: &str, kind: v1::job_event::Kind) {
        let _ = self.events.send(v1::JobEvent {
            job_id: job.to_string(),
            seconds: self.started.elapsed().as_secs_f64(),
            kind: Some(kind),
        });
    }

    fn emit_worker(&self, worker: &str, change: &str, detail: &str) {
        self.emit(
            "",
            v1::job_event::Kind::Worker(v1::WorkerChange {
                worker: worker.to_string(),
                change: change.to_string(),
                detail: detail.to_string(),
            }),
        );
    }
}
