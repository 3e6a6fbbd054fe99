//! Everything on the wire between PLAHX processes.
//!
//! - [`v1`]: the gRPC schema between the coordinator and its workers (`proto/plahx.proto`) and
//!   the code tonic and prost generate from it;
//! - [`bench`]: the echo service of `plahx bench cluster` (`proto/bench.proto`);
//! - [`grpc`]: server and channel builders (keepalive, size limits, TCP_NODELAY), the bearer
//!   token, the loopback-only rule and the `--ready-file` listener;
//! - [`shm`]: iceoryx2 shared memory for generation messages when both ends share a host;
//! - [`host`]: the host id exchanged at Join and the `auto` transport rule;
//! - [`bus`]: zenoh membership (liveliness tokens) and run events.
//!
//! ```
//! use plahx_proto::v1::{envelope::Signal, Bound, Envelope};
//! let e = Envelope { run_id: "r1".into(), from_island: 2, signal: Some(Signal::Bound(Bound { value: 7 })) };
//! assert!(matches!(e.signal, Some(Signal::Bound(Bound { value: 7 }))));
//! ```

pub mod bus;
pub mod grpc;
pub mod host;
pub mod shm;

/// Version 1 of the schema (`package plahx.v1`).
pub mod v1 {
    tonic::include_proto!("plahx.v1");
}

/// The benchmark's echo service (`package plahx.bench.v1`).
pub mod bench {
    tonic::include_proto!("plahx.bench.v1");
}
