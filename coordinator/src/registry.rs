//! The workers the coordinator knows: who joined, over which transport their generation
//! messages travel, when each was last heard of, and the channel to send it messages.
//!
//! A worker is *live* from the moment its `Exchange` stream is attached until it is lost:
//! its stream ends or fails (a killed process closes its sockets), its lease runs out (a
//! stopped process sends no heartbeats), or its zenoh liveliness token disappears. A lost
//! worker is removed; if it comes back it joins anew with a new id.

use plahx_proto::v1;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tokio::sync::mpsc::UnboundedSender;

/// How a worker's generation messages (`Step`, `StepDone`) travel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transport {
    Grpc,
    Shm,
}

impl Transport {
    pub fn name(self) -> &'static str {
        match self {
            Transport::Grpc => "grpc",
            Transport::Shm => "shm",
        }
    }
}

/// Where to send a worker's messages. Every message carries the next number of one
/// sequence per attachment, so that the worker can merge the gRPC and shared-memory
/// channels back into the order they were sent in.
#[derive(Clone)]
pub struct Outbox {
    /// The gRPC `Exchange` response stream: control messages, and generation messages when
    /// the transport is gRPC.
    pub grpc: UnboundedSender<Result<v1::CoordinatorMessage, tonic::Status>>,
    /// The shared-memory link for generation messages (transport = shm).
    pub shm: Option<Arc<crate::shm::ShmOut>>,
    sequence: Arc<Mutex<u64>>,
}

impl Outbox {
    pub fn new(
        grpc: UnboundedSender<Result<v1::CoordinatorMessage, tonic::Status>>,
        shm: Option<Arc<crate::shm::ShmOut>>,
    ) -> Outbox {
        Outbox {
            grpc,
            shm,
            sequence: Arc::new(Mutex::new(0)),
        }
    }

    /// Sends a control message (always over gRPC). Returns false if the stream is gone.
    pub fn control(&self, body: v1::coordinator_message::Body) -> bool {
        let mut sequence = self.sequence.lock().unwrap_or_else(|p| p.into_inner());
        *sequence += 1;
        self.grpc
            .send(Ok(v1::CoordinatorMessage {
                seq: *sequence,
                body: Some(body),
            }))
            .is_ok()
    }

    /// Sends a generation message over the worker's data transport (gRPC when shared
    /// memory cannot take it); says which channel took it, `None` if the stream is gone.
    pub fn data(&self, body: v1::coordinator_message::Body) -> Option<Transport> {
        // The lock spans numbering and sending, so numbers leave in order on each channel.
        let mut sequence = self.sequence.lock().unwrap_or_else(|p| p.into_inner());
        *sequence += 1;
        let msg = v1::CoordinatorMessage {
            seq: *sequence,
            body: Some(body),
        };
        if let Some(shm) = &self.shm {
            match shm.send(prost::Message::encode_to_vec(&msg)) {
                Ok(()) => return Some(Transport::Shm),
                Err((_, e)) => {
                    tracing::debug!("shared memory refused a frame, sent over gRPC: {e}")
                }
            }
        }
        self.grpc.send(Ok(msg)).is_ok().then_some(Transport::Grpc)
    }
}

/// One joined worker.
#[derive(Clone)]
pub struct WorkerEntry {
    pub id: String,
    pub name: String,
    pub host_id: String,
    pub threads: u32,
    pub transport: Transport,
    pub last_seen: Instant,
    /// Set once the `Exchange` stream is attached.
    pub outbox: Option<Outbox>,
    /// Jobs that hold this worker (the scheduler gives each worker to one job at a time;
    /// after a loss, a job may borrow a busy worker rather than stall).
    pub jobs: std::collections::BTreeSet<String>,
}

/// All workers by id (ids are assigned in join order: w1, w2, …, so sorting by id is
/// sorting by age).
#[derive(Default)]
pub struct Registry {
    workers: BTreeMap<String, WorkerEntry>,
    joined: u64,
}

impl Registry {
    /// Records a join and returns the new worker's id.
    pub fn join(
        &mut self,
        name: String,
        host_id: String,
        threads: u32,
        transport: Transport,
    ) -> String {
        self.joined += 1;
        let id = format!("w{:04}", self.joined);
        self.workers.insert(
            id.clone(),
            WorkerEntry {
                id: id.clone(),
                name,
                host_id,
                threads: threads.max(1),
                transport,
                last_seen: Instant::now(),
                outbox: None,
                jobs: Default::default(),
            },
        );
        id
    }

    pub fn attach(&mut self, id: &str, outbox: Outbox) -> bool {
        match self.workers.get_mut(id) {
            Some(w) if w.outbox.is_none() => {
                w.outbox = Some(outbox);
                w.last_seen = Instant::now();
                true
            }
            _ => false,
        }
    }

    pub fn touch(&mut self, id: &str) {
        if let Some(w) = self.workers.get_mut(id) {
            w.last_seen = Instant::now();
        }
    }

    /// Removes a worker; returns it if it was there.
    pub fn remove(&mut self, id: &str) -> Option<WorkerEntry> {
        self.workers.remove(id)
    }

    /// Forgets every worker (at shutdown: their outboxes and shared-memory links close).
    pub fn clear(&mut self) {
        self.workers.clear();
    }

    pub fn get(&self, id: &str) -> Option<&WorkerEntry> {
        self.workers.get(id)
    }

    /// Workers with an attached stream, by id.
    pub fn live(&self) -> Vec<WorkerEntry> {
        self.workers
            .values()
            .filter(|w| w.outbox.is_some())
            .cloned()
            .collect()
    }

    /// Live workers no job holds, by id.
    pub fn free(&self) -> Vec<WorkerEntry> {
        self.live()
            .into_iter()
            .filter(|w| w.jobs.is_empty())
            .collect()
    }

    /// Gives worker `id` to `job`.
    pub fn claim(&mut self, id: &str, job: &str) {
        if let Some(w) = self.workers.get_mut(id) {
            w.jobs.insert(job.to_string());
        }
    }

    /// Takes every worker back from `job`.
    pub fn release(&mut self, job: &str) {
        for w in self.workers.values_mut() {
            w.jobs.remove(job);
        }
    }

    /// Live workers silent for longer than `lease`.
    pub fn expired(&self, lease: std::time::Duration) -> Vec<String> {
        let now = Instant::now();
        self.workers
            .values()
            .filter(|w| w.outbox.is_some() && now.duration_since(w.last_seen) > lease)
            .map(|w| w.id.clone())
            .collect()
    }

    /// Workers that joined but never attached their stream within `grace`.
    pub fn stale_joins(&self, grace: std::time::Duration) -> Vec<String> {
        let now = Instant::now();
        self.workers
            .values()
            .filter(|w| w.outbox.is_none() && now.duration_since(w.last_seen) > grace)
            .map(|w| w.id.clone())
            .collect()
    }
}
