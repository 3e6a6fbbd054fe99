//! Membership: a worker holds a liveliness token under `plahx/<cluster>/workers/<name>`; the
//! coordinator watches that key space and gets [`MembershipEvent::Joined`] and
//! [`MembershipEvent::Left`].
//!
//! zenoh aggregates tokens per key: if two sessions hold the same worker name, the key stays
//! alive until both are gone, so worker names must be unique within a cluster (the
//! coordinator enforces that at Join).

use super::{check_name, Bus, BusError};
use zenoh::handlers::FifoChannelHandler;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};

/// The key of a worker's token.
pub fn worker_key(cluster: &str, name: &str) -> String {
    format!("plahx/{cluster}/workers/{name}")
}

/// A worker's presence: it is a member while this value lives (and its process and
/// connection are alive). Dropping it, or closing the session, makes it leave.
#[derive(Debug)]
pub struct MemberToken {
    _token: LivelinessToken,
    name: String,
}

impl MemberToken {
    /// The worker name the token announces.
    pub fn name(&self) -> &str {
        &self.name
    }
}

/// A change of membership.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MembershipEvent {
    /// A worker's token appeared (or already existed when the watch started).
    Joined(String),
    /// A worker's token disappeared: it left, died, lost its connection, or its lease ran out.
    Left(String),
}

/// The coordinator's view of the workers' tokens.
pub struct MembershipWatch {
    subscriber: Subscriber<FifoChannelHandler<Sample>>,
    prefix: String,
}

impl Bus {
    /// Declares this process as worker `name` of the bus's cluster.
    pub async fn declare_member(&self, name: &str) -> Result<MemberToken, BusError> {
        check_name("worker name", name)?;
        let token = self
            .session
            .liveliness()
            .declare_token(worker_key(&self.cluster, name))
            .await
            .map_err(|e| BusError::zenoh("declare liveliness token", e))?;
        Ok(MemberToken {
            _token: token,
            name: name.to_string(),
        })
    }

    /// Watches the workers of the bus's cluster. Workers already present are reported as
    /// `Joined` first (liveliness history).
    pub async fn watch_members(&self) -> Result<MembershipWatch, BusError> {
        let subscriber = self
            .session
            .liveliness()
            .declare_subscriber(worker_key(&self.cluster, "*"))
            .history(true)
            .await
            .map_err(|e| BusError::zenoh("declare liveliness subscriber", e))?;
        Ok(MembershipWatch {
            subscriber,
            prefix: worker_key(&self.cluster, ""),
        })
    }
}

impl MembershipWatch {
    /// The next change; `None` once the session is closed.
    pub async fn next(&mut self) -> Option<MembershipEvent> {
        loop {
            let sample = self.subscriber.recv_async().await.ok()?;
            if let Some(event) = self.event_of(&sample) {
                return Some(event);
            }
        }
    }

    /// The next change if one is already queued (never waits).
    pub fn try_next(&mut self) -> Option<MembershipEvent> {
        while let Ok(Some(sample)) = self.subscriber.try_recv() {
            if let Some(event) = self.event_of(&sample) {
                return Some(event);
            }
        }
        None
    }

    fn event_of(&self, sample: &Sample) -> Option<MembershipEvent> {
        let name = sample.key_expr().as_str().strip_prefix(&self.prefix)?;
        if check_name("worker name", name).is_err() {
            tracing::warn!("ignoring liveliness token {}", sample.key_expr());
            return None;
        }
        Some(match sample.kind() {
            SampleKind::Put => MembershipEvent::Joined(name.to_string()),
            SampleKind::Delete => MembershipEvent::Left(name.to_string()),
        })
    }
}
