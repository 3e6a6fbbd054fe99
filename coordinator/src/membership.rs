//! zenoh membership: every worker holds a liveliness token named by its worker id, and a
//! token that disappears makes the worker lost, like an ended gRPC stream or a lease that
//! ran out. Whichever of the three notices first wins; the others find the worker gone.
//!
//! Why a third signal: a killed process closes its gRPC stream at once, but a hung host
//! or a network partition does not. zenoh's session lease (announced by both ends, with
//! keep-alives four times per lease) notices those independently of the gRPC heartbeats,
//! and the same tokens let any zenoh client (`plahx watch zenoh/HOST:PORT`) see the members.

use crate::state::Shared;
use plahx_proto::bus::{Bus, MembershipEvent};
use std::sync::Arc;

/// Watches the workers' tokens until the coordinator stops.
pub async fn watch(shared: Arc<Shared>, bus: Arc<Bus>) {
    let mut members = match bus.watch_members().await {
        Ok(m) => m,
        Err(e) => {
            tracing::warn!("zenoh membership off: {e}");
            return;
        }
    };
    while let Some(event) = members.next().await {
        match event {
            MembershipEvent::Joined(id) => tracing::debug!(worker = %id, "liveliness token up"),
            MembershipEvent::Left(id) => {
                if shared.registry().get(&id).is_some() {
                    shared.worker_lost(&id, "its zenoh liveliness token disappeared");
                }
            }
        }
    }
}
