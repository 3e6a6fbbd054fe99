//! The PLAHX coordinator: accepts jobs (and tasks in words, which it translates into jobs),
//! grounds each task once, places its islands on the workers it has, owns f_global, the
//! archive and termination (the same [`plahx_core::plahx::Driver`] as the in-process
//! planner), validates every plan a worker reports, and journals jobs to its state directory.
//!
//! Modules:
//! - [`options`]: settings (the bind and token rules are `plahx_proto::grpc`'s);
//! - [`registry`]: the workers and how to reach them;
//! - [`state`]: what the network tasks and the job drivers share;
//! - [`service`]: the `Cluster` (workers) and `Jobs` (clients) gRPC services;
//! - [`scheduler`]: the job queue, workers pulling jobs as they free up;
//! - [`job`]: one job from submission to validated result;
//! - [`solve`]: a task in words, translated here and planned as jobs;
//! - [`archipelago`]: a job's islands on the workers, behind the core's `Archipelago` trait,
//!   and [`lending`], its bookkeeping of searches idle workers borrow;
//! - [`journal`]: the state directory;
//! - [`membership`] and [`events`]: zenoh liveliness tokens and run events;
//! - [`shm`]: the shared-memory data path to workers on this host.

pub mod archipelago;
pub mod events;
pub mod job;
pub mod journal;
pub mod lending;
pub mod membership;
pub mod options;
pub mod registry;
pub mod scheduler;
pub mod service;
pub mod shm;
pub mod solve;
pub mod state;

pub use options::CoordinatorOptions;

use plahx_proto::grpc::{check_bind, write_ready_file, AuthError, ListenError, TokenCheck};
use plahx_proto::v1::{cluster_server::ClusterServer, jobs_server::JobsServer};
use state::Shared;
use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;
use tonic::service::interceptor::InterceptedService;

/// Why the coordinator could not start or stopped.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error("{0}")]
    Config(String),
    #[error(transparent)]
    Refused(#[from] AuthError),
    #[error("--zenoh: {0}")]
    ZenohRefused(AuthError),
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        addr: SocketAddr,
        source: std::io::Error,
    },
    #[error("state directory {dir}: {source}")]
    StateDir { dir: String, source: std::io::Error },
    #[error(transparent)]
    ReadyFile(ListenError),
    #[error("gRPC server: {0}")]
    Server(#[from] tonic::transport::Error),
}

/// Runs the coordinator until `shutdown` resolves.
pub async fn serve(
    mut options: CoordinatorOptions,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), ServeError> {
    check_bind(options.listen, options.token.as_ref())?;
    if let Some(zenoh) = options.zenoh_listen {
        check_bind(zenoh, options.token.as_ref()).map_err(ServeError::ZenohRefused)?;
    }
    let journal = match &options.state_dir {
        Some(dir) => Some(
            journal::Journal::open(dir).map_err(|source| ServeError::StateDir {
                dir: dir.display().to_string(),
                source,
            })?,
        ),
        None => None,
    };
    let listener = tokio::net::TcpListener::bind(options.listen)
        .await
        .map_err(|source| ServeError::Bind {
            addr: options.listen,
            source,
        })?;
    let bound = listener.local_addr().map_err(|source| ServeError::Bind {
        addr: options.listen,
        source,
    })?;
    let max = options.max_message_bytes;
    let token = TokenCheck::new(options.token.as_ref());
    let ready_file = options.ready_file.clone();
    let shm = shm::config(&options).map_err(ServeError::Config)?;
    let bus = match options.zenoh_listen {
        Some(listen) => {
            let config = plahx_proto::bus::BusConfig::coordinator(listen).with_lease(options.lease);
            let bus = plahx_proto::bus::Bus::open(&config, &options.cluster)
                .await
                .map_err(|e| ServeError::Config(format!("--zenoh {listen}: {e}")))?;
            options.zenoh_listen = bus.listen_addr();
            tracing::info!(
                "zenoh membership and events on tcp/{}",
                bus.listen_addr().map_or(String::new(), |a| a.to_string())
            );
            Some(Arc::new(bus))
        }
        None => None,
    };
    let shared = Arc::new(Shared::new(options, journal, shm));
    let cluster = ClusterServer::new(service::ClusterService {
        shared: shared.clone(),
    })
    .max_decoding_message_size(max)
    .max_encoding_message_size(max);
    let jobs = JobsServer::new(service::JobsService {
        shared: shared.clone(),
    })
    .max_decoding_message_size(max)
    .max_encoding_message_size(max);
    tokio::spawn(watch_leases(shared.clone()));
    if let Some(bus) = &bus {
        tokio::spawn(membership::watch(shared.clone(), bus.clone()));
        tokio::spawn(events::publish(shared.clone(), bus.clone()));
    }
    tokio::spawn(scheduler::schedule(shared.clone()));
    // Jobs a previous life of this coordinator accepted but did not finish run again.
    let unfinished = shared
        .journal()
        .map(|mut j| j.take_unfinished())
        .unwrap_or_default();
    for (id, spec) in unfinished {
        tracing::info!(job = %id, "resuming a job the previous coordinator did not finish");
        let _ = shared.submit(&id, spec.into(), false);
    }
    let grpc = plahx_proto::grpc::GrpcOptions {
        keepalive_interval: Duration::from_secs(5),
        keepalive_timeout: Duration::from_secs(10),
        ..Default::default()
    };
    let server = plahx_proto::grpc::server_builder(&grpc)
        .add_service(InterceptedService::new(cluster, token.clone()))
        .add_service(InterceptedService::new(jobs, token));
    tracing::info!(%bound, "coordinator listening");
    if let Some(file) = &ready_file {
        write_ready_file(file, bound).map_err(ServeError::ReadyFile)?;
    }
    let incoming = plahx_proto::grpc::accepting(listener);
    let served = server
        .serve_with_incoming_shutdown(incoming, shutdown)
        .await;
    release_shared_memory(&shared).await;
    if let Some(bus) = bus.and_then(|b| Arc::try_unwrap(b).ok()) {
        let _ = bus.close().await;
    }
    served?;
    Ok(())
}

/// Closes every worker's shared-memory link and removes the prefix's files once no
/// process uses them any more (workers of `plahx cluster` are stopped first).
async fn release_shared_memory(shared: &Arc<Shared>) {
    let Some(config) = shared.shm.clone() else {
        return;
    };
    shared.registry().clear();
    let removed = tokio::task::spawn_blocking(move || {
        shm::remove_prefix_when_idle(&config, Duration::from_secs(3)).map(|_| config)
    })
    .await;
    match removed {
        Ok(Ok(config)) => tracing::debug!(prefix = config.prefix(), "shared memory removed"),
        Ok(Err(e)) => tracing::info!("shared memory left in place: {e}"),
        Err(e) => tracing::warn!("shared-memory cleanup: {e}"),
    }
}

/// Declares lost the workers whose lease ran out, and forgets joins never attached.
async fn watch_leases(shared: Arc<Shared>) {
    let lease = shared.options.lease;
    let mut tick = tokio::time::interval(Duration::from_millis(100));
    loop {
        tick.tick().await;
        let expired = shared.registry().expired(lease);
        for id in expired {
            shared.worker_lost(
                &id,
                &format!("silent for more than {:.1} s", lease.as_secs_f64()),
            );
        }
        let stale = shared.registry().stale_joins(Duration::from_secs(30));
        for id in stale {
            shared.registry().remove(&id);
        }
    }
}
