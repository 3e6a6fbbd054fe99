//! The gRPC schema between the PLAHX coordinator and its workers (`proto/plahx.proto`) and the
//! code tonic and prost generate from it.
//!
//! ```
//! use plahx_proto::v1::{envelope::Signal, Bound, Envelope};
//! let e = Envelope { run_id: "r1".into(), from_island: 2, signal: Some(Signal::Bound(Bound { value: 7 })) };
//! assert!(matches!(e.signal, Some(Signal::Bound(Bound { value: 7 }))));
//! ```

/// Version 1 of the schema (`package plahx.v1`).
pub mod v1 {
    tonic::include_proto!("plahx.v1");
}
