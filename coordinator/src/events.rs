//! Run events in the two forms people and scripts read them, and their publication on
//! zenoh (`plahx/<cluster>/runs/<job>/events`, see `plahx_proto::bus`).
//!
//! The gRPC `Watch` stream carries [`v1::JobEvent`]s; zenoh carries the JSON of
//! [`to_json`] with the text of [`to_line`] beside it, so that a zenoh watcher prints the
//! same lines as a gRPC one without knowing the proto. Events without a job (workers joining
//! and lost) are published under the run name [`CLUSTER_RUN`].

use crate::state::Shared;
use plahx_proto::bus::{Bus, EventPublisher};
use plahx_proto::v1::{self, job_event::Kind};
use std::collections::HashMap;
use std::sync::Arc;

/// The zenoh run name of cluster-wide events.
pub const CLUSTER_RUN: &str = "cluster";

fn bound_text(b: u32) -> String {
    if b == u32::MAX {
        "∞".into()
    } else {
        b.to_string()
    }
}

/// One event as a line of text (`plahx watch`).
pub fn to_line(e: &v1::JobEvent) -> String {
    let what = match &e.kind {
        Some(Kind::Accepted(a)) => format!(
            "accepted |A|={} |F|={} workers={}",
            a.ground_actions,
            a.ground_facts,
            a.workers.join(",")
        ),
        Some(Kind::Generation(g)) => format!(
            "generation {} f_global={} archive={}",
            g.generation,
            bound_text(g.f_global),
            g.archive
        ),
        Some(Kind::Plan(p)) => format!(
            "plan cost={} island={} generation={}",
            p.cost, p.island, p.generation
        ),
        Some(Kind::Worker(w)) => format!("worker {} {} {}", w.worker, w.change, w.detail),
        Some(Kind::Solve(s)) if s.plan_job.is_empty() => s.stage.clone(),
        Some(Kind::Solve(s)) => format!("{} Z #{} as job {}", s.stage, s.attempt, s.plan_job),
        Some(Kind::Result(r)) if r.error.is_empty() => "finished".to_string(),
        Some(Kind::Result(r)) => format!("failed: {}", r.error),
        None => "?".into(),
    };
    let job = if e.job_id.is_empty() { "-" } else { &e.job_id };
    format!("{:>9.3}s {job} {what}", e.seconds)
}

/// One event as JSON (`plahx watch --json`).
pub fn to_json(e: &v1::JobEvent) -> serde_json::Value {
    let (kind, body) = match &e.kind {
        Some(Kind::Accepted(a)) => (
            "accepted",
            serde_json::json!({"ground_actions": a.ground_actions, "ground_facts": a.ground_facts, "workers": a.workers}),
        ),
        Some(Kind::Generation(g)) => (
            "generation",
            serde_json::json!({"generation": g.generation, "f_global": g.f_global, "archive": g.archive}),
        ),
        Some(Kind::Plan(p)) => (
            "plan",
            serde_json::json!({"cost": p.cost, "island": p.island, "generation": p.generation}),
        ),
        Some(Kind::Worker(w)) => (
            "worker",
            serde_json::json!({"worker": w.worker, "change": w.change, "detail": w.detail}),
        ),
        Some(Kind::Solve(s)) => (
            "solve",
            serde_json::json!({"stage": s.stage, "attempt": s.attempt, "plan_job": s.plan_job, "z": s.z}),
        ),
        Some(Kind::Result(r)) => ("result", serde_json::json!({"error": r.error})),
        None => ("unknown", serde_json::json!({})),
    };
    serde_json::json!({"job": e.job_id, "seconds": e.seconds, "kind": kind, "event": body})
}

/// Publishes every coordinator event on zenoh until the coordinator stops.
pub async fn publish(shared: Arc<Shared>, bus: Arc<Bus>) {
    let mut events = shared.events.subscribe();
    let mut publishers: HashMap<String, EventPublisher<serde_json::Value>> = HashMap::new();
    loop {
        let event = match events.recv().await {
            Ok(e) => e,
            Err(tokio::sync::broadcast::error::RecvError::Lagged(n)) => {
                tracing::warn!("zenoh events: {n} events skipped (the bus is slower than the run)");
                continue;
            }
            Err(tokio::sync::broadcast::error::RecvError::Closed) => return,
        };
        let run = if event.job_id.is_empty() {
            CLUSTER_RUN.to_string()
        } else {
            event.job_id.clone()
        };
        if !publishers.contains_key(&run) {
            match bus.event_publisher(&run).await {
                Ok(p) => {
                    publishers.insert(run.clone(), p);
                }
                Err(e) => {
                    tracing::warn!(%run, "zenoh events: {e}");
                    continue;
                }
            }
        }
        let mut json = to_json(&event);
        json["text"] = serde_json::Value::String(to_line(&event));
        if let Err(e) = publishers[&run].publish(&json).await {
            tracing::warn!(%run, "zenoh events: {e}");
        }
        if matches!(event.kind, Some(Kind::Result(_))) {
            publishers.remove(&run);
        }
    }
}
