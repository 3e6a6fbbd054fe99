//! The worker's side of the shared-memory data path (see `plahx_coordinator::shm`).
//!
//! - [`open`] opens the link the coordinator offered at Join. Its sending half carries the
//!   worker's `StepDone` messages; a frame shared memory cannot take goes over gRPC instead.
//! - [`Resequencer`] merges the two inbound channels: the coordinator numbers every message
//!   of a session, and an `AssignIslands` over gRPC must reach the job before the `Step` that
//!   follows it over shared memory, even when the `Step` arrives first.

use plahx_proto::shm::{AsyncShmReceiver, LinkId, ShmConfig, ShmLink, ShmSender, Side};
use plahx_proto::v1;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// An open link: the sending half (shared by the job threads) and the inbound frames.
pub struct WorkerLink {
    pub sender: Arc<Mutex<ShmSender>>,
    pub frames: AsyncShmReceiver,
}

/// Opens the worker's side of the link named by the coordinator's offer.
pub fn open(offer: &v1::ShmOffer, cluster: &str, worker: &str) -> Result<WorkerLink, String> {
    let mut config = ShmConfig::new(&offer.prefix).map_err(|e| e.to_string())?;
    if offer.max_message_bytes > 0 {
        config.max_frame_len = offer.max_message_bytes as usize;
    }
    // The coordinator decides for its cluster; one that predates the field sends 0, which
    // was the behaviour then.
    config.spin_before_wait = Duration::from_micros(offer.spin_before_wait_us);
    let id = LinkId::new(cluster, worker).map_err(|e| e.to_string())?;
    let link = ShmLink::open(&config, &id, Side::Worker).map_err(|e| e.to_string())?;
    let (sender, receiver) = link.split();
    Ok(WorkerLink {
        sender: Arc::new(Mutex::new(sender)),
        frames: receiver.into_async().map_err(|e| e.to_string())?,
    })
}

/// Sends `msg` over shared memory; `false` when it must go over gRPC.
pub fn send(sender: &Mutex<ShmSender>, msg: &v1::WorkerMessage) -> bool {
    let frame = prost::Message::encode_to_vec(msg);
    let mut sender = sender.lock().unwrap_or_else(|p| p.into_inner());
    match sender.send(&frame) {
        Ok(()) => true,
        Err(e) => {
            tracing::debug!("shared memory refused a frame, sending it over gRPC: {e}");
            false
        }
    }
}

/// Puts the coordinator's messages back in the order it sent them.
///
/// ```
/// use plahx_proto::v1::CoordinatorMessage;
/// use plahx_worker::shm::Resequencer;
/// let msg = |seq| CoordinatorMessage { seq, body: None };
/// let mut r = Resequencer::default();
/// assert!(r.push(msg(2)).is_empty());
/// assert_eq!(r.push(msg(1)).iter().map(|m| m.seq).collect::<Vec<_>>(), [1, 2]);
/// assert_eq!(r.push(msg(0)).len(), 1); // unnumbered: at once
/// ```
#[derive(Default)]
pub struct Resequencer {
    delivered: u64,
    held: BTreeMap<u64, v1::CoordinatorMessage>,
}

impl Resequencer {
    /// The messages that are now in order, oldest first.
    pub fn push(&mut self, msg: v1::CoordinatorMessage) -> Vec<v1::CoordinatorMessage> {
        if msg.seq == 0 {
            return vec![msg];
        }
        if msg.seq <= self.delivered {
            tracing::warn!(seq = msg.seq, "a message arrived twice; ignored");
            return Vec::new();
        }
        self.held.insert(msg.seq, msg);
        let mut ready = Vec::new();
        while let Some(next) = self.held.remove(&(self.delivered + 1)) {
            self.delivered += 1;
            ready.push(next);
        }
        ready
    }

    /// Messages waiting for an earlier one.
    pub fn held(&self) -> usize {
        self.held.len()
    }
}
