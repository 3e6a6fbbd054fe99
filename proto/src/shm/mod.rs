//! Shared-memory transport between a coordinator and a worker on the same host (iceoryx2).
//!
//! Payloads are opaque bytes: the cluster sends prost-encoded messages through it. One
//! [`ShmLink`] is a duplex channel between two processes made of four iceoryx2 services, two
//! per direction:
//!
//! - `plahx/<cluster>/<worker>/<direction>/frames`: publish-subscribe, payload `[u8]` with a
//!   [`FrameHeader`] user header (sequence number), one publisher and one subscriber;
//! - `plahx/<cluster>/<worker>/<direction>/wake`: an event service; the sender notifies after
//!   each frame, so the receiver sleeps in the listener (with a timeout) instead of polling.
//!
//! `<direction>` is `to-worker` or `to-coordinator` ([`Direction`]). Every file iceoryx2 creates
//! carries the per-instance prefix of [`ShmConfig`], so tests and clusters running side by
//! side never see each other's resources. [`ShmLink::open`] removes what dead processes of the
//! prefix left ([`cleanup_stale`]); after the last link of the prefix closed, [`remove_prefix`]
//! removes the rest, and [`leftover_files`] proves that nothing is left behind.
//!
//! Frame sizes: frames start in segments of [`ShmConfig::initial_frame_len`] bytes that grow by
//! powers of two as larger frames are sent, up to [`ShmConfig::max_frame_len`]; a larger frame
//! is refused with [`ShmError::FrameTooLarge`] (nothing is sent), and the caller sends it over
//! gRPC instead. Chunking was not built: the generation messages (migrants, conflict deltas,
//! bounds) are kilobytes, and the one large message (the ground task) travels over gRPC at Join.
//!
//! Threads: the ports are created with iceoryx2's `ipc_threadsafe` service type, so a
//! [`ShmSender`] and a [`ShmReceiver`] are `Send` and may live on different threads. Sending
//! never blocks (it is safe inside async code); receiving blocks in the listener, and async code
//! awaits [`AsyncShmReceiver::recv`] instead ([`ShmReceiver::into_async`]), which registers the
//! listener's socket with the tokio reactor: no thread in between, so one wake-up per frame.
//! Both kinds of receiver poll for [`ShmConfig::spin_before_wait`] before they sleep.

mod cleanup;
mod link;

pub use cleanup::{cleanup_stale, leftover_files, remove_prefix, CleanupReport};
pub use link::{AsyncShmReceiver, FrameHeader, ShmLink, ShmReceiver, ShmSender};

use iceoryx2::prelude::{FileName, SemanticString};
use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// Errors of the shared-memory transport.
#[derive(Debug, thiserror::Error)]
pub enum ShmError {
    /// The prefix is not usable as the start of a file name.
    #[error("invalid iceoryx2 prefix {prefix:?}: {reason}")]
    InvalidPrefix {
        prefix: String,
        reason: &'static str,
    },
    /// A cluster or worker name cannot be part of an iceoryx2 service name.
    #[error("invalid shared-memory service name {name:?}: {reason}")]
    InvalidName { name: String, reason: String },
    /// A frame is longer than [`ShmConfig::max_frame_len`]; nothing was sent.
    #[error(
        "frame of {len} bytes exceeds the shared-memory limit of {max} bytes (send it over gRPC)"
    )]
    FrameTooLarge { len: usize, max: usize },
    /// The peer's subscriber did not take the frame (it is gone, or its queue is full).
    #[error("the peer did not take the frame (no subscriber connected, or its queue of {depth} frames is full)")]
    NotDelivered { depth: usize },
    /// The peer did not open its side of the link in time.
    #[error("the peer did not open its side of shared-memory link {link} within {timeout:?}")]
    PeerTimeout { link: String, timeout: Duration },
    /// Frames were lost between sender and receiver (sequence numbers jumped).
    #[error("shared-memory frames lost: expected sequence {expected}, received {received}")]
    FramesLost { expected: u64, received: u64 },
    /// An iceoryx2 call failed; `what` says which step.
    #[error("iceoryx2: {what}: {detail}")]
    Iceoryx { what: &'static str, detail: String },
    /// [`remove_prefix`] was called while processes still use the prefix.
    #[error("iceoryx2 prefix {prefix:?} is still used by {alive_nodes} live node(s); close their links first")]
    StillInUse { prefix: String, alive_nodes: usize },
    /// Listing or removing files failed.
    #[error("{path}: {source}")]
    Io {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
}

impl ShmError {
    pub(crate) fn iceoryx(what: &'static str, e: impl fmt::Debug) -> Self {
        ShmError::Iceoryx {
            what,
            detail: format!("{e:?}"),
        }
    }
}

/// Settings of one iceoryx2 instance: the file-name prefix and the frame limits.
///
/// The prefix becomes iceoryx2's global prefix, so every shared-memory segment, socket and
/// node file of this instance starts with it. Both ends of a link must use the same prefix
/// (the coordinator sends it to the worker at Join).
///
/// ```
/// use plahx_proto::shm::ShmConfig;
/// let c = ShmConfig::new("plahx_c1_").unwrap();
/// assert_eq!(c.prefix(), "plahx_c1_");
/// assert!(ShmConfig::new("a/b").is_err());
/// assert_ne!(ShmConfig::unique("t").prefix(), ShmConfig::unique("t").prefix());
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShmConfig {
    prefix: String,
    /// Largest frame the link carries, in bytes; larger ones get [`ShmError::FrameTooLarge`].
    pub max_frame_len: usize,
    /// Size of the first frame segments; they double when a larger frame is sent.
    pub initial_frame_len: usize,
    /// Frames a receiver may have queued before sends fail with [`ShmError::NotDelivered`].
    pub queue_depth: usize,
    /// How long a receiver polls shared memory before it sleeps in the listener
    /// ([`DEFAULT_SPIN`]). An answer that comes within it skips the wake-up of a sleeping
    /// thread, which is most of a round trip; a wait that outlasts it costs this much CPU
    /// once. Zero sleeps at once.
    pub spin_before_wait: Duration,
}

/// The receivers' default [`ShmConfig::spin_before_wait`]: long enough for a peer that
/// answers at once (a 64 KiB echo takes ≈ 17 µs here), short enough that a receive thread
/// waiting for a generation's report (hundreds of ms) spends ≤ 0.1 % of a core on it.
pub const DEFAULT_SPIN: Duration = Duration::from_micros(50);

/// Longest prefix accepted: it leaves room for iceoryx2's own names in a 255-byte file name.
const MAX_PREFIX_LEN: usize = 64;

impl ShmConfig {
    /// A config with `prefix` (letters, digits, `_`, `-`, `.`; at most 64 bytes) and default
    /// limits: 16 MiB frames at most, 64 KiB initial segments, 64 queued frames, receivers
    /// that poll for [`DEFAULT_SPIN`] before they sleep.
    pub fn new(prefix: &str) -> Result<Self, ShmError> {
        let bad = |reason| ShmError::InvalidPrefix {
            prefix: prefix.to_string(),
            reason,
        };
        if prefix.is_empty() {
            return Err(bad("empty"));
        }
        if prefix.len() > MAX_PREFIX_LEN {
            return Err(bad("longer than 64 bytes"));
        }
        if !prefix
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'))
        {
            return Err(bad("only letters, digits, '_', '-' and '.' are allowed"));
        }
        if prefix.starts_with('.') {
            return Err(bad("must not start with '.'"));
        }
        Ok(ShmConfig {
            prefix: prefix.to_string(),
            max_frame_len: 16 << 20,
            initial_frame_len: 64 << 10,
            queue_depth: 64,
            spin_before_wait: DEFAULT_SPIN,
        })
    }

    /// A prefix no other instance uses: `plahx_<label>_<pid>_<counter>_<nanos>_`. Tests and
    /// `plahx cluster` use it so that parallel runs never share resources. `label` is reduced
    /// to its allowed characters.
    pub fn unique(label: &str) -> Self {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let label: String = label
            .chars()
            .filter(|c| c.is_ascii_alphanumeric())
            .take(16)
            .collect();
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let prefix = format!(
            "plahx_{label}_{}_{}_{nanos:x}_",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        );
        ShmConfig::new(&prefix).expect("generated prefix is valid")
    }

    /// The prefix every iceoryx2 file of this instance starts with.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// iceoryx2's config: its defaults (no config file is read) with our prefix.
    pub(crate) fn iceoryx_config(&self) -> Result<iceoryx2::config::Config, ShmError> {
        let mut config = iceoryx2::config::Config::default();
        config.global.prefix =
            FileName::new(self.prefix.as_bytes()).map_err(|e| ShmError::InvalidPrefix {
                prefix: self.prefix.clone(),
                reason: if matches!(
                    e,
                    iceoryx2::prelude::SemanticStringError::ExceedsMaximumLength
                ) {
                    "too long"
                } else {
                    "not a file name"
                },
            })?;
        Ok(config)
    }
}

/// Which way frames flow on a service.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Direction {
    /// From the coordinator to the worker.
    ToWorker,
    /// From the worker to the coordinator.
    ToCoordinator,
}

impl Direction {
    fn as_str(self) -> &'static str {
        match self {
            Direction::ToWorker => "to-worker",
            Direction::ToCoordinator => "to-coordinator",
        }
    }
}

/// Which end of a link this process is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// Sends [`Direction::ToWorker`], receives [`Direction::ToCoordinator`].
    Coordinator,
    /// Sends [`Direction::ToCoordinator`], receives [`Direction::ToWorker`].
    Worker,
}

impl Side {
    /// The direction this side sends.
    pub fn outgoing(self) -> Direction {
        match self {
            Side::Coordinator => Direction::ToWorker,
            Side::Worker => Direction::ToCoordinator,
        }
    }

    /// The direction this side receives.
    pub fn incoming(self) -> Direction {
        match self {
            Side::Coordinator => Direction::ToCoordinator,
            Side::Worker => Direction::ToWorker,
        }
    }
}

/// Names one link: the cluster (or run) and the worker at its far end.
///
/// ```
/// use plahx_proto::shm::{Direction, LinkId};
/// let id = LinkId::new("run-7", "w1").unwrap();
/// assert_eq!(id.service_name(Direction::ToWorker, "frames"), "plahx/run-7/w1/to-worker/frames");
/// assert!(LinkId::new("a/b", "w").is_err());
/// ```
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct LinkId {
    cluster: String,
    worker: String,
}

impl LinkId {
    /// Both names must be non-empty, at most 64 bytes, of letters, digits, `_`, `-`, `.`.
    pub fn new(cluster: &str, worker: &str) -> Result<Self, ShmError> {
        for name in [cluster, worker] {
            let ok = !name.is_empty()
                && name.len() <= 64
                && name
                    .bytes()
                    .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'));
            if !ok {
                return Err(ShmError::InvalidName {
                    name: name.to_string(),
                    reason: "use 1 to 64 letters, digits, '_', '-' or '.'".into(),
                });
            }
        }
        Ok(LinkId {
            cluster: cluster.to_string(),
            worker: worker.to_string(),
        })
    }

    /// The iceoryx2 service name of one of the link's services (`kind` = `frames` or `wake`).
    pub fn service_name(&self, direction: Direction, kind: &str) -> String {
        format!(
            "plahx/{}/{}/{}/{kind}",
            self.cluster,
            self.worker,
            direction.as_str()
        )
    }
}

impl fmt::Display for LinkId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.cluster, self.worker)
    }
}
