//! Everything on the wire between PLAHX processes.
//!
//! - [`v1`]: the gRPC schema between the coordinator, its workers and its clients
//!   (`proto/plahx.proto`, compiled by tonic and prost), and [`convert`], the checked
//!   conversions between its island messages and the core's;
//! - [`bench`]: the echo service of `plahx bench cluster` (`proto/bench.proto`);
//! - [`grpc`]: server and channel builders (keepalive, size limits, TCP_NODELAY), the bearer
//!   token, the loopback-only rule and the `--ready-file` listener;
//! - [`shm`]: iceoryx2 shared memory for generation messages when both ends share a host;
//! - [`host`]: the host id exchanged at Join and the `auto` transport rule;
//! - [`bus`]: zenoh membership (liveliness tokens) and run events.
//!
//! ```
//! use plahx_proto::v1::{input_signal::Kind, Bound, InputSignal};
//! let s = InputSignal { kind: Some(Kind::Bound(Bound { value: 7 })) };
//! let core = plahx_core::plahx::InputSignal::try_from(s).unwrap();
//! assert_eq!(core, plahx_core::plahx::InputSignal::Bound { value: 7 });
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

pub mod convert;

/// The protocol version a coordinator and a worker must agree on at `Join`.
pub const PROTOCOL_VERSION: u32 = 2;
