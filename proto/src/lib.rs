//! Everything on the wire between the PLAHX coordinator, its workers and its clients: the gRPC
//! schema (`proto/plahx.proto`, compiled by tonic and prost into [`v1`]) and the checked
//! conversions between its island messages and the core's ([`convert`]).
//!
//! ```
//! use plahx_proto::v1::{input_signal::Kind, Bound, InputSignal};
//! let s = InputSignal { kind: Some(Kind::Bound(Bound { value: 7 })) };
//! let core = plahx_core::plahx::InputSignal::try_from(s).unwrap();
//! assert_eq!(core, plahx_core::plahx::InputSignal::Bound { value: 7 });
//! ```

/// Version 1 of the schema (`package plahx.v1`).
pub mod v1 {
    tonic::include_proto!("plahx.v1");
}

pub mod convert;

/// The protocol version a coordinator and a worker must agree on at `Join`.
pub const PROTOCOL_VERSION: u32 = 1;
