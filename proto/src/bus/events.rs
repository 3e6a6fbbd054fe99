//! Run events: typed JSON under `plahx/<cluster>/runs/<run>/events`.
//!
//! The coordinator publishes (generation, f_global, plan found, worker joined or lost: the
//! event type is the coordinator's); `plahx watch` subscribes to one run or to all runs of a
//! cluster. Delivery is best effort and not replayed: a watcher sees what is published while
//! it is connected (the final result comes from the client service, not from here).

use super::{check_name, Bus, BusError};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::marker::PhantomData;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::sample::Sample;

/// The key of a run's events; `run = "*"` matches every run.
pub fn run_events_key(cluster: &str, run: &str) -> String {
    format!("plahx/{cluster}/runs/{run}/events")
}

/// Publishes the events of one run as JSON.
pub struct EventPublisher<T> {
    publisher: Publisher<'static>,
    _event: PhantomData<fn(&T)>,
}

/// One received event and the run it belongs to.
#[derive(Clone, Debug, PartialEq)]
pub struct RunEvent<T> {
    pub run: String,
    pub event: T,
}

/// Receives the events of one run, or of every run of a cluster.
pub struct EventSubscriber<T> {
    subscriber: Subscriber<FifoChannelHandler<Sample>>,
    prefix: String,
    _event: PhantomData<fn() -> T>,
}

impl Bus {
    /// A publisher for the events of `run`.
    pub async fn event_publisher<T: Serialize>(
        &self,
        run: &str,
    ) -> Result<EventPublisher<T>, BusError> {
        check_name("run id", run)?;
        let publisher = self
            .session
            .declare_publisher(run_events_key(&self.cluster, run))
            .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
            .await
            .map_err(|e| BusError::zenoh("declare publisher", e))?;
        Ok(EventPublisher {
            publisher,
            _event: PhantomData,
        })
    }

    /// A subscriber to the events of `run` (`None`: every run of the cluster).
    pub async fn event_subscriber<T: DeserializeOwned>(
        &self,
        run: Option<&str>,
    ) -> Result<EventSubscriber<T>, BusError> {
        if let Some(run) = run {
            check_name("run id", run)?;
        }
        let subscriber = self
            .session
            .declare_subscriber(run_events_key(&self.cluster, run.unwrap_or("*")))
            .await
            .map_err(|e| BusError::zenoh("declare subscriber", e))?;
        Ok(EventSubscriber {
            subscriber,
            prefix: format!("plahx/{}/runs/", self.cluster),
            _event: PhantomData,
        })
    }
}

impl<T: Serialize> EventPublisher<T> {
    /// Publishes one event.
    pub async fn publish(&self, event: &T) -> Result<(), BusError> {
        let json = serde_json::to_vec(event).map_err(|source| BusError::BadEvent {
            key: self.publisher.key_expr().to_string(),
            source,
        })?;
        self.publisher
            .put(json)
            .await
            .map_err(|e| BusError::zenoh("publish event", e))
    }
}

impl<T: DeserializeOwned> EventSubscriber<T> {
    /// The next event; `None` once the session is closed. An event that is not valid JSON
    /// for `T` is an `Err` (the subscription goes on).
    pub async fn next(&mut self) -> Option<Result<RunEvent<T>, BusError>> {
        let sample = self.subscriber.recv_async().await.ok()?;
        let key = sample.key_expr().as_str();
        let run = key
            .strip_prefix(&self.prefix)
            .and_then(|rest| rest.strip_suffix("/events"))
            .unwrap_or(key)
            .to_string();
        let bytes = sample.payload().to_bytes();
        Some(
            serde_json::from_slice(&bytes)
                .map(|event| RunEvent { run, event })
                .map_err(|source| BusError::BadEvent {
                    key: key.to_string(),
                    source,
                }),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::{BusConfig, MembershipEvent};
    use serde::Deserialize;
    use std::time::Duration;

    #[derive(Serialize, Deserialize, Debug, PartialEq, Clone)]
    struct Generation {
        m: u32,
        f_global: Option<u64>,
    }

    const PATIENCE: Duration = Duration::from_secs(20);

    #[test]
    fn events_and_membership_flow_from_router_to_client_and_back() {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .unwrap();
        runtime.block_on(async {
            let cluster = format!("unit{}", std::process::id());
            let coordinator = Bus::open(
                &BusConfig::coordinator("127.0.0.1:0".parse().unwrap()),
                &cluster,
            )
            .await
            .unwrap();
            let router = coordinator.listen_addr().unwrap();
            let watcher = Bus::open(&BusConfig::member(router), &cluster)
                .await
                .unwrap();

            // Membership: a token declared and dropped in the watcher's session.
            let mut members = coordinator.watch_members().await.unwrap();
            let token = watcher.declare_member("w7").await.unwrap();
            let joined = tokio::time::timeout(PATIENCE, members.next())
                .await
                .unwrap();
            assert_eq!(joined, Some(MembershipEvent::Joined("w7".into())));
            drop(token);
            let left = tokio::time::timeout(PATIENCE, members.next())
                .await
                .unwrap();
            assert_eq!(left, Some(MembershipEvent::Left("w7".into())));

            // Events: the coordinator publishes, the watcher subscribes to every run.
            let mut events = watcher.event_subscriber::<Generation>(None).await.unwrap();
            let publisher = coordinator
                .event_publisher::<Generation>("run-1")
                .await
                .unwrap();
            let sent = Generation {
                m: 3,
                f_global: Some(12),
            };
            // A subscription takes a moment to reach the router: publish until one arrives.
            let received = loop {
                publisher.publish(&sent).await.unwrap();
                match tokio::time::timeout(Duration::from_millis(200), events.next()).await {
                    Ok(event) => break event.expect("subscriber open").unwrap(),
                    Err(_) => continue,
                }
            };
            assert_eq!(
                received,
                RunEvent {
                    run: "run-1".into(),
                    event: sent
                }
            );

            // Malformed JSON on the key space is an error, not a panic.
            coordinator
                .session()
                .put(run_events_key(&cluster, "run-2"), "{not json")
                .await
                .unwrap();
            let bad = loop {
                match tokio::time::timeout(PATIENCE, events.next())
                    .await
                    .unwrap()
                    .unwrap()
                {
                    Err(e) => break e,
                    Ok(_) => continue, // a late duplicate of the retries above
                }
            };
            assert!(matches!(bad, BusError::BadEvent { .. }), "{bad}");
            watcher.close().await.unwrap();
            coordinator.close().await.unwrap();
        });
    }

    #[test]
    fn names_with_key_expression_syntax_are_refused() {
        assert!(check_name("run id", "a*b").is_err());
        assert!(check_name("run id", "").is_err());
        assert!(check_name("run id", &"x".repeat(65)).is_err());
    }
}
