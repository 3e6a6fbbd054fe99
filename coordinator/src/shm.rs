//! The shared-memory data path to workers on the coordinator's host.
//!
//! gRPC stays the control channel (Join, Assign with the ground task, RunJob, EndJob,
//! heartbeats); the generation messages (`Step` down, `StepDone` up) travel over one
//! [`plahx_proto::shm::ShmLink`] per worker, under the cluster's iceoryx2 prefix.
//!
//! - [`ShmOut`] is the coordinator's sending half, shared by every clone of the worker's
//!   [`crate::registry::Outbox`]. A frame that shared memory cannot take (too large, the
//!   peer's queue full, the peer not yet subscribed) goes over gRPC instead; the worker puts
//!   both channels back in order by the sequence number every message carries.
//! - A receive task decodes the worker's frames and hands them to [`crate::service::handle`],
//!   exactly as if they had come over gRPC. It stops when the last `ShmOut` clone is dropped
//!   (the worker left or was lost), which also closes the coordinator's iceoryx2 node.
//! - [`remove_prefix_when_idle`] runs at shutdown: once no node of the prefix is alive, the
//!   prefix's files are removed, so `plahx cluster` leaves nothing in `/dev/shm`.

use crate::state::Shared;
use plahx_proto::shm::{LinkId, ShmConfig, ShmError, ShmLink, ShmSender, Side};
use plahx_proto::v1;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The sending half of a worker's link (see the module comment).
pub struct ShmOut {
    sender: Mutex<ShmSender>,
    /// Dropped with the last clone of the outbox: the receive task stops.
    _stop: tokio::sync::oneshot::Sender<()>,
}

impl ShmOut {
    /// Sends one encoded message; `Err` hands it back for gRPC.
    pub fn send(&self, frame: Vec<u8>) -> Result<(), (Vec<u8>, ShmError)> {
        let mut sender = self.sender.lock().unwrap_or_else(|p| p.into_inner());
        match sender.send(&frame) {
            Ok(()) => Ok(()),
            Err(e) => Err((frame, e)),
        }
    }
}

/// The shared-memory settings of this coordinator: `None` when shared memory is off.
pub fn config(options: &crate::CoordinatorOptions) -> Result<Option<ShmConfig>, String> {
    if !options.shm {
        return Ok(None);
    }
    let mut config = match &options.shm_prefix {
        Some(prefix) => ShmConfig::new(prefix).map_err(|e| format!("--shm-prefix: {e}"))?,
        None => ShmConfig::unique("coord"),
    };
    config.spin_before_wait = options.shm_spin;
    Ok(Some(config))
}

/// The offer for a worker's `JoinReply`: where its link lives.
pub fn offer(config: &ShmConfig, cluster: &str, worker: &str) -> v1::ShmOffer {
    v1::ShmOffer {
        prefix: config.prefix().to_string(),
        to_worker: format!("plahx/{cluster}/{worker}/to-worker"),
        to_coordinator: format!("plahx/{cluster}/{worker}/to-coordinator"),
        max_message_bytes: config.max_frame_len as u64,
        spin_before_wait_us: config.spin_before_wait.as_micros() as u64,
    }
}

/// Opens the coordinator's side of `worker`'s link and starts its receive task.
pub fn open(shared: &Arc<Shared>, worker: &str) -> Result<Arc<ShmOut>, String> {
    let config = shared
        .shm
        .as_ref()
        .ok_or("shared memory is switched off on this coordinator")?;
    let id = LinkId::new(&shared.options.cluster, worker).map_err(|e| e.to_string())?;
    let link = ShmLink::open(config, &id, Side::Coordinator).map_err(|e| e.to_string())?;
    let (sender, receiver) = link.split();
    let (stop_tx, mut stop_rx) = tokio::sync::oneshot::channel::<()>();
    let mut frames = receiver.into_async().map_err(|e| e.to_string())?;
    let shared = shared.clone();
    let worker = worker.to_string();
    tokio::spawn(async move {
        loop {
            tokio::select! {
                _ = &mut stop_rx => break,
                frame = frames.recv_with(|b: &[u8]| <v1::WorkerMessage as prost::Message>::decode(b)) => match frame {
                    Some(Ok(Ok(msg))) => crate::service::handle(&shared, &worker, msg, crate::registry::Transport::Shm),
                    Some(Ok(Err(e))) => tracing::warn!(%worker, "undecodable shared-memory frame: {e}"),
                    Some(Err(e)) => tracing::warn!(%worker, "shared memory: {e}"),
                    None => break,
                },
            }
        }
        // Dropping `frames` closes its iceoryx2 ports before a shutdown removes the prefix.
        drop(frames);
    });
    Ok(Arc::new(ShmOut {
        sender: Mutex::new(sender),
        _stop: stop_tx,
    }))
}

/// Removes the prefix's files once no node of it is alive, waiting at most `patience` for
/// the last links to close. Returns what it could not remove, with the reason.
pub fn remove_prefix_when_idle(config: &ShmConfig, patience: Duration) -> Result<(), ShmError> {
    let deadline = Instant::now() + patience;
    loop {
        match plahx_proto::shm::remove_prefix(config) {
            Err(ShmError::StillInUse { .. }) if Instant::now() < deadline => {
                std::thread::sleep(Duration::from_millis(20));
            }
            other => return other.map(|_| ()),
        }
    }
}
