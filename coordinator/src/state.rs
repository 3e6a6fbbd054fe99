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
}

/// A running job as the network side sees it.
pub struct JobSlot {
    pub inbox: Sender<JobInput>,
    pub cancel: Arc<AtomicBool>,
}

pub struct Shared {
    pub options: CoordinatorOptions,
    registry: Mutex<Registry>,
    jobs: Mutex<BTreeMap<String, JobSlot>>,
    pub events: broadcast::Sender<v1::JobEvent>,
    pub journal: Option<Mutex<Journal>>,
    pub started: Instant,
    /// Jobs finished since this coordinator started.
    pub finished: std::sync::atomic::AtomicU32,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panicking holder leaves the data consistent enough for the coordinator to go on
    // (every critical section is a few map operations).
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Shared {
    pub fn new(options: CoordinatorOptions, journal: Option<Journal>) -> Shared {
        Shared {
            options,
            registry: Mutex::new(Registry::default()),
            jobs: Mutex::new(BTreeMap::new()),
            events: broadcast::channel(4096).0,
            journal: journal.map(Mutex::new),
            started: Instant::now(),
            finished: Default::default(),
        }
    }

    pub fn registry(&self) -> MutexGuard<'_, Registry> {
        lock(&self.registry)
    }

    pub fn journal(&self) -> Option<MutexGuard<'_, Journal>> {
        self.journal.as_ref().map(lock)
    }

    pub fn add_job(&self, id: &str, slot: JobSlot) -> bool {
        let mut jobs = lock(&self.jobs);
        if jobs.contains_key(id) {
            return false;
        }
        jobs.insert(id.to_string(), slot);
        true
    }

    pub fn remove_job(&self, id: &str) {
        lock(&self.jobs).remove(id);
    }

    pub fn running_jobs(&self) -> usize {
        lock(&self.jobs).len()
    }

    /// Asks a running job to stop; false if there is no such job.
    pub fn cancel_job(&self, id: &str) -> bool {
        match lock(&self.jobs).get(id) {
            Some(slot) => {
                slot.cancel.store(true, Ordering::SeqCst);
                true
            }
            None => false,
        }
    }

    /// Delivers a worker's message to the job it belongs to. Messages for unknown jobs are
    /// dropped and logged (a job that ended, or a confused peer).
    pub fn route(&self, job: &str, input: JobInput) {
        let jobs = lock(&self.jobs);
        match jobs.get(job) {
            Some(slot) => {
                let _ = slot.inbox.send(input);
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
        for slot in lock(&self.jobs).values() {
            let _ = slot.inbox.send(JobInput::WorkerLost {
                worker: id.to_string(),
                why: why.to_string(),
            });
        }
        self.emit_worker(&w.name, "lost", why);
    }

    /// Tells every running job that a worker is ready (it may take islands of a lost one).
    pub fn worker_ready(&self, id: &str) {
        let name = self
            .registry()
            .get(id)
            .map(|w| w.name.clone())
            .unwrap_or_default();
        for slot in lock(&self.jobs).values() {
            let _ = slot.inbox.send(JobInput::WorkerJoined {
                worker: id.to_string(),
            });
        }
        self.emit_worker(&name, "joined", id);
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
