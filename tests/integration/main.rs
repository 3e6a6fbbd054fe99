//! Workspace integration tests: one target, one module per concern. They run the real
//! `plahx` binary as a subprocess, the way a user does.

mod cli;
mod cluster;
mod common;
mod corpus;
mod crosscheck;
mod deploy;
mod domains;
mod mutex;
mod plahx;
mod solve_cluster;
mod sweep;
mod translate;
mod transport;
