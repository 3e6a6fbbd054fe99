//! What islands tell each other, and the boundary they say it through.
//!
//! An island never touches another island's state. It publishes [`Signal`]s through an
//! [`IslandLink`] and collects the ones addressed to it; the link decides the routing:
//! migrants go to the ring successor, conflict deltas to every other island, plans to the
//! coordinator (which owns the archive) with the bound they imply to everyone. The
//! in-process link ([`InProcessHub`]) uses one channel per island plus a shared atomic for
//! f_global; the cluster links (gRPC between hosts, iceoryx2 shared memory on one host)
//! implement the same trait.

use super::conflicts::ConflictEvent;
use super::local::Fitness;
use crate::search::SharedBound;
use serde::{Deserialize, Serialize};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Mutex;

pub type IslandId = u32;

/// An individual sent to another island.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Migrant {
    pub genome: Vec<u32>,
    pub fitness: Fitness,
}

/// The messages between islands and the coordinator.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Signal {
    /// The sender's best individuals, for its ring successor.
    Migrants {
        from: IslandId,
        generation: u32,
        migrants: Vec<Migrant>,
    },
    /// Conflicts the sender observed in one generation, for every other island to apply.
    ConflictDeltas {
        from: IslandId,
        generation: u32,
        events: Vec<ConflictEvent>,
    },
    /// A validated plan (global action indices), for the coordinator's archive.
    PlanFound {
        from: IslandId,
        individual: u32,
        generation: u32,
        cost: u32,
        plan: Vec<u32>,
    },
    /// f_global was lowered to `value`.
    Bound { value: u32 },
    /// The coordinator ends the search.
    Stop,
}

/// An island's side of the exchange.
pub trait IslandLink: Send + Sync {
    /// Sends a signal from island `from`; the link routes it by kind.
    fn publish(&self, from: IslandId, signal: Signal);
    /// Signals delivered to `island` since the last call, in arrival order.
    fn collect(&self, island: IslandId) -> Vec<Signal>;
    /// This side's view of f_global, read by local searches.
    fn bound(&self) -> &SharedBound;
}

/// Channels between islands in one process, and the coordinator's inbox.
///
/// ```
/// use plahx_core::plahx::{InProcessHub, IslandLink, Signal};
/// let hub = InProcessHub::new(3);
/// hub.publish(0, Signal::Migrants { from: 0, generation: 5, migrants: vec![] });
/// assert_eq!(hub.collect(1).len(), 1); // ring successor of 0
/// assert!(hub.collect(2).is_empty());
/// hub.publish(2, Signal::PlanFound { from: 2, individual: 4, generation: 1, cost: 7, plan: vec![0] });
/// assert_eq!(hub.bound().get(), 7);
/// assert_eq!(hub.collect_coordinator().len(), 1);
/// ```
pub struct InProcessHub {
    senders: Vec<Mutex<Sender<Signal>>>,
    receivers: Vec<Mutex<Receiver<Signal>>>,
    coordinator_tx: Mutex<Sender<Signal>>,
    coordinator_rx: Mutex<Receiver<Signal>>,
    bound: SharedBound,
}

impl InProcessHub {
    pub fn new(islands: usize) -> InProcessHub {
        Self::with_bound(islands, SharedBound::unbounded())
    }

    pub fn with_bound(islands: usize, bound: SharedBound) -> InProcessHub {
        let (senders, receivers) = (0..islands)
            .map(|_| {
                let (tx, rx) = channel();
                (Mutex::new(tx), Mutex::new(rx))
            })
            .unzip();
        let (ctx, crx) = channel();
        InProcessHub {
            senders,
            receivers,
            coordinator_tx: Mutex::new(ctx),
            coordinator_rx: Mutex::new(crx),
            bound,
        }
    }

    fn send_to(&self, island: usize, signal: Signal) {
        // A closed channel means the receiving island is gone; its mail is moot.
        let _ = self.senders[island].lock().expect("hub lock").send(signal);
    }

    /// Plans found since the last call (the coordinator's inbox).
    pub fn collect_coordinator(&self) -> Vec<Signal> {
        self.coordinator_rx
            .lock()
            .expect("hub lock")
            .try_iter()
            .collect()
    }

    /// Sends `signal` to every island (the coordinator's broadcast, e.g. `Stop`).
    pub fn broadcast(&self, signal: Signal) {
        for i in 0..self.senders.len() {
            self.send_to(i, signal.clone());
        }
    }
}

impl IslandLink for InProcessHub {
    fn publish(&self, from: IslandId, signal: Signal) {
        let n = self.senders.len();
        let from = from as usize;
        match signal {
            Signal::Migrants { .. } => {
                if n > 1 {
                    self.send_to((from + 1) % n, signal);
                }
            }
            Signal::ConflictDeltas { .. } => {
                for i in (0..n).filter(|&i| i != from) {
                    self.send_to(i, signal.clone());
                }
            }
            Signal::PlanFound { cost, .. } => {
                // The atomic is the broadcast of the new bound in one process.
                self.bound.offer(cost);
                let _ = self.coordinator_tx.lock().expect("hub lock").send(signal);
            }
            Signal::Bound { value } => {
                self.bound.offer(value);
            }
            Signal::Stop => self.broadcast(Signal::Stop),
        }
    }

    fn collect(&self, island: IslandId) -> Vec<Signal> {
        self.receivers[island as usize]
            .lock()
            .expect("hub lock")
            .try_iter()
            .collect()
    }

    fn bound(&self) -> &SharedBound {
        &self.bound
    }
}
