//! Host identity, and the rule that picks a worker's data transport.
//!
//! Two processes can share iceoryx2 memory when they see the same `/dev/shm` and the same
//! `/tmp/iceoryx2`: the same kernel boot and the same mount namespace. [`HostId`] is exactly
//! that pair (plus the host name, for people reading logs): `/etc/machine-id` alone would be
//! wrong for two containers of one image on one host, which share it but not their `/dev/shm`.
//! The coordinator and the worker exchange their ids at Join; `auto` takes shared memory
//! when they are equal.

use std::fmt;
use std::str::FromStr;

/// Identifies "same kernel, same filesystem view". Compare ids with `==`.
///
/// ```
/// use plahx_proto::host::HostId;
/// let here = HostId::current();
/// assert_eq!(here, HostId::current());
/// assert_eq!(here.as_str().parse::<HostId>().unwrap(), here);
/// ```
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct HostId(String);

impl HostId {
    /// This process's id: `hostname/boot-id/mount-namespace`. Parts that cannot be read
    /// (no `/proc`) fall back to `/etc/machine-id`, then to `unknown`.
    pub fn current() -> Self {
        let read = |path: &str| {
            std::fs::read_to_string(path)
                .ok()
                .map(|s| s.trim().to_string())
                .filter(|s| !s.is_empty())
        };
        let hostname = read("/proc/sys/kernel/hostname").unwrap_or_else(|| "localhost".into());
        let boot = read("/proc/sys/kernel/random/boot_id")
            .or_else(|| read("/etc/machine-id"))
            .unwrap_or_else(|| "unknown".into());
        let mounts = std::fs::read_link("/proc/self/ns/mnt")
            .map(|p| p.to_string_lossy().into_owned())
            .unwrap_or_else(|_| "mnt:unknown".into());
        HostId(format!("{hostname}/{boot}/{mounts}"))
    }

    /// The id as text (what travels in the Join message).
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for HostId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl FromStr for HostId {
    type Err = TransportError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.trim().is_empty() {
            return Err(TransportError::EmptyHostId);
        }
        Ok(HostId(s.trim().to_string()))
    }
}

/// What a worker was asked to use for generation messages (`--transport`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum TransportChoice {
    /// Shared memory when the host ids match, gRPC otherwise.
    #[default]
    Auto,
    /// Always gRPC.
    Grpc,
    /// Shared memory; an error when the coordinator is on another host.
    Shm,
}

/// The transport that carries a worker's generation messages (gRPC stays the control channel).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Transport {
    Grpc,
    Shm,
}

impl Transport {
    pub fn as_str(self) -> &'static str {
        match self {
            Transport::Grpc => "grpc",
            Transport::Shm => "shm",
        }
    }
}

/// Why a transport could not be chosen.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum TransportError {
    #[error(
        "--transport shm needs the coordinator on this host (coordinator {remote}, worker {local})"
    )]
    NotSameHost { local: HostId, remote: HostId },
    #[error("unknown transport {0:?} (expected auto, grpc or shm)")]
    Unknown(String),
    #[error("empty host id")]
    EmptyHostId,
}

impl TransportChoice {
    /// The rule: `auto` is shm exactly when both ends have the same [`HostId`].
    ///
    /// ```
    /// use plahx_proto::host::{HostId, Transport, TransportChoice};
    /// let a: HostId = "h/boot/mnt:[1]".parse().unwrap();
    /// let b: HostId = "h/boot/mnt:[2]".parse().unwrap();
    /// assert_eq!(TransportChoice::Auto.resolve(&a, &a), Ok(Transport::Shm));
    /// assert_eq!(TransportChoice::Auto.resolve(&a, &b), Ok(Transport::Grpc));
    /// assert!(TransportChoice::Shm.resolve(&a, &b).is_err());
    /// ```
    pub fn resolve(self, local: &HostId, remote: &HostId) -> Result<Transport, TransportError> {
        let same_host = local == remote;
        match self {
            TransportChoice::Grpc => Ok(Transport::Grpc),
            TransportChoice::Auto if same_host => Ok(Transport::Shm),
            TransportChoice::Auto => Ok(Transport::Grpc),
            TransportChoice::Shm if same_host => Ok(Transport::Shm),
            TransportChoice::Shm => Err(TransportError::NotSameHost {
                local: local.clone(),
                remote: remote.clone(),
            }),
        }
    }
}

impl FromStr for TransportChoice {
    type Err = TransportError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "auto" => Ok(TransportChoice::Auto),
            "grpc" => Ok(TransportChoice::Grpc),
            "shm" => Ok(TransportChoice::Shm),
            other => Err(TransportError::Unknown(other.to_string())),
        }
    }
}
