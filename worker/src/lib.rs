//! The PLAHX worker (cluster mode): runs the local searches of the islands it is given.
//!
//! A worker evolves `plahx_core::plahx::Island`s exactly as the in-process driver does; only
//! its `IslandLink` differs, carrying signals over the gRPC stream of `plahx-proto` (or
//! iceoryx2 shared memory on one host). The daemon is the next stage of work.
