//! The PLAHX coordinator (cluster mode): translation, grounding, f_global and the archive.
//!
//! It owns what `plahx_core::plahx::run` owns in one process — the archive Π*, f_global and the
//! termination test — and hands islands to worker processes over the gRPC schema of
//! `plahx-proto`. The single-process planner (`plahx plan`) does not need this crate; the
//! daemon is the next stage of work.
