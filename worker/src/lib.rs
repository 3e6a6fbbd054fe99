//! The PLAHX worker: joins a coordinator, receives the ground task once per job, and runs the
//! generations of the islands placed on it (`plahx_core::plahx::Island::evolve`, on a rayon
//! pool), exactly as the in-process planner does; or runs a whole job when asked. It
//! reconnects with backoff when the coordinator goes away.
//!
//! Modules: [`job`] (a job's islands on one thread), [`fast_downward`] (whole jobs of
//! Fast Downward planners).

pub mod fast_downward;
pub mod job;

use job::{JobCommand, JobOut};
use plahx_proto::v1::{
    self, cluster_client::ClusterClient, coordinator_message::Body as C, worker_message::Body as W,
};
use plahx_proto::PROTOCOL_VERSION;
use std::collections::BTreeMap;
use std::future::Future;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc::{unbounded_channel, UnboundedSender};
use tokio_stream::wrappers::UnboundedReceiverStream;
use tonic::transport::{Channel, Endpoint};

/// How the worker runs.
#[derive(Clone, Debug)]
pub struct WorkerOptions {
    /// The coordinator's URL, e.g. `http://127.0.0.1:50551`.
    pub coordinator: String,
    pub threads: usize,
    /// "auto" (shared memory when on the coordinator's host), "grpc" or "shm".
    pub transport: String,
    pub token: Option<String>,
    pub name: String,
    pub max_message_bytes: usize,
    /// The longest wait between reconnection attempts.
    pub max_backoff: Duration,
}

impl Default for WorkerOptions {
    fn default() -> Self {
        WorkerOptions {
            coordinator: "http://127.0.0.1:50551".into(),
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            transport: "auto".into(),
            token: None,
            name: String::new(),
            max_message_bytes: 256 << 20,
            max_backoff: Duration::from_secs(5),
        }
    }
}

/// Why a session with the coordinator ended.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error("cannot reach the coordinator at {url}: {source}")]
    Connect {
        url: String,
        source: tonic::transport::Error,
    },
    #[error("invalid coordinator URL `{0}`")]
    Url(String),
    #[error("the coordinator refused: {0}")]
    Refused(tonic::Status),
    #[error("the connection failed: {0}")]
    Stream(tonic::Status),
    #[error("the coordinator ended the stream")]
    Ended,
    #[error("{0}")]
    Shm(String),
}

impl SessionError {
    /// Errors that retrying cannot fix (a wrong token, another protocol version).
    pub fn is_permanent(&self) -> bool {
        matches!(self, SessionError::Refused(s) if matches!(s.code(), tonic::Code::Unauthenticated | tonic::Code::FailedPrecondition | tonic::Code::InvalidArgument))
    }
}

/// Adds the bearer token to every request.
#[derive(Clone)]
pub struct AddToken(pub Option<Arc<str>>);

impl tonic::service::Interceptor for AddToken {
    fn call(
        &mut self,
        mut request: tonic::Request<()>,
    ) -> Result<tonic::Request<()>, tonic::Status> {
        if let Some(t) = &self.0 {
            let value = format!("Bearer {t}").parse().map_err(|_| {
                tonic::Status::invalid_argument("the token is not a valid header value")
            })?;
            request.metadata_mut().insert("authorization", value);
        }
        Ok(request)
    }
}

/// A gRPC channel to `url` with the cluster's transport settings.
pub async fn connect(url: &str) -> Result<Channel, SessionError> {
    Endpoint::from_shared(url.to_string())
        .map_err(|_| SessionError::Url(url.to_string()))?
        .connect_timeout(Duration::from_secs(3))
        .tcp_nodelay(true)
        .http2_keep_alive_interval(Duration::from_secs(5))
        .keep_alive_timeout(Duration::from_secs(10))
        .keep_alive_while_idle(true)
        .connect()
        .await
        .map_err(|source| SessionError::Connect {
            url: url.to_string(),
            source,
        })
}

/// Runs until `shutdown` resolves, reconnecting with exponential backoff; returns early only
/// for errors retrying cannot fix.
pub async fn run(
    options: WorkerOptions,
    shutdown: impl Future<Output = ()>,
) -> Result<(), SessionError> {
    tokio::pin!(shutdown);
    let leaving = Arc::new(tokio::sync::Notify::new());
    let mut backoff = Duration::from_millis(100);
    loop {
        let started = Instant::now();
        let s = session(&options, leaving.clone());
        tokio::pin!(s);
        let outcome = tokio::select! {
            _ = &mut shutdown => {
                // Close the stream cleanly, so the coordinator sees a worker leave, not fail.
                leaving.notify_one();
                let _ = tokio::time::timeout(Duration::from_millis(500), &mut s).await;
                return Ok(());
            }
            r = &mut s => r,
        };
        match outcome {
            Ok(()) => tracing::info!("session ended"),
            Err(e) if e.is_permanent() => return Err(e),
            Err(e) => tracing::warn!("{e}; reconnecting in {:.1} s", backoff.as_secs_f64()),
        }
        if started.elapsed() > Duration::from_secs(10) {
            backoff = Duration::from_millis(100);
        }
        tokio::select! {
            _ = &mut shutdown => return Ok(()),
            _ = tokio::time::sleep(backoff) => {}
        }
        backoff = (backoff * 2).min(options.max_backoff);
    }
}

struct JobHandle {
    commands: Sender<JobCommand>,
    cancel: Arc<AtomicBool>,
}

/// One connection to the coordinator, from `Join` to the end of its stream.
async fn session(
    options: &WorkerOptions,
    leaving: Arc<tokio::sync::Notify>,
) -> Result<(), SessionError> {
    let channel = connect(&options.coordinator).await?;
    let token = AddToken(options.token.clone().map(Arc::from));
    let mut client = ClusterClient::with_interceptor(channel, token)
        .max_decoding_message_size(options.max_message_bytes)
        .max_encoding_message_size(options.max_message_bytes);
    let reply = client
        .join(v1::JoinRequest {
            protocol_version: PROTOCOL_VERSION,
            name: options.name.clone(),
            host_id: host_id(),
            threads: options.threads as u32,
            pid: std::process::id(),
            transport: options.transport.clone(),
        })
        .await
        .map_err(SessionError::Refused)?
        .into_inner();
    if reply.protocol_version != PROTOCOL_VERSION {
        return Err(SessionError::Refused(tonic::Status::failed_precondition(
            format!(
                "coordinator speaks protocol {}, this worker {PROTOCOL_VERSION}",
                reply.protocol_version
            ),
        )));
    }
    let id = reply.worker_id.clone();
    tracing::info!(worker = %id, transport = %reply.transport, "joined");
    let (out_tx, out_rx) = unbounded_channel::<v1::WorkerMessage>();
    let _ = out_tx.send(v1::WorkerMessage {
        body: Some(W::Hello(v1::Hello {
            worker_id: id.clone(),
        })),
    });
    // The outbound stream ends (cleanly) when every sender is gone or the worker leaves.
    let (fwd_tx, fwd_rx) = unbounded_channel();
    let mut out_rx = out_rx;
    tokio::spawn(async move {
        loop {
            tokio::select! {
                _ = leaving.notified() => break,
                m = out_rx.recv() => match m {
                    Some(m) => {
                        if fwd_tx.send(m).is_err() {
                            break;
                        }
                    }
                    None => break,
                },
            }
        }
    });
    let outbound = UnboundedReceiverStream::new(fwd_rx);
    let mut inbound = client
        .exchange(outbound)
        .await
        .map_err(SessionError::Refused)?
        .into_inner();
    let grpc_out = out_tx.clone();
    let control: Arc<dyn Fn(v1::WorkerMessage) + Send + Sync> = Arc::new(move |m| {
        let _ = grpc_out.send(m);
    });
    let data = control.clone();
    let out = JobOut { data, control };
    let heartbeat = tokio::spawn(heartbeats(
        out_tx.clone(),
        Duration::from_millis(reply.heartbeat_ms.max(20) as u64),
    ));
    let mut jobs: BTreeMap<String, JobHandle> = BTreeMap::new();
    let result = loop {
        let msg = match inbound.message().await {
            Ok(Some(m)) => m,
            Ok(None) => break Err(SessionError::Ended),
            Err(s) => break Err(SessionError::Stream(s)),
        };
        match msg.body {
            Some(C::Assign(a)) => assign(&mut jobs, a, &out, options.threads),
            Some(C::Step(s)) => match jobs.get(&s.job_id) {
                Some(j) => {
                    let _ = j.commands.send(JobCommand::Step(s));
                }
                None => tracing::warn!(job = %s.job_id, "step for a job this worker does not hold"),
            },
            Some(C::EndJob(e)) => {
                if let Some(j) = jobs.remove(&e.job_id) {
                    j.cancel.store(true, Ordering::SeqCst);
                    let _ = j.commands.send(JobCommand::End);
                }
            }
            Some(C::RunJob(r)) => run_whole(&mut jobs, r, &out, options.threads),
            Some(C::Pong(_)) | Some(C::Heartbeat(_)) => {}
            Some(C::Shutdown(s)) => {
                tracing::warn!("the coordinator ended this session: {}", s.reason);
                break Ok(());
            }
            None => {}
        }
    };
    heartbeat.abort();
    for (_, j) in jobs {
        j.cancel.store(true, Ordering::SeqCst);
        let _ = j.commands.send(JobCommand::End);
    }
    result
}

async fn heartbeats(out: UnboundedSender<v1::WorkerMessage>, every: Duration) {
    let mut tick = tokio::time::interval(every);
    loop {
        tick.tick().await;
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_millis() as u64);
        let beat = v1::WorkerMessage {
            body: Some(W::Heartbeat(v1::Heartbeat { sent_unix_ms: now })),
        };
        if out.send(beat).is_err() {
            return;
        }
    }
}

fn assign(
    jobs: &mut BTreeMap<String, JobHandle>,
    a: v1::AssignIslands,
    out: &JobOut,
    threads: usize,
) {
    if let Some(j) = jobs.get(&a.job_id) {
        let _ = j.commands.send(JobCommand::Assign(a));
        return;
    }
    let (tx, rx) = std::sync::mpsc::channel();
    let cancel = Arc::new(AtomicBool::new(false));
    jobs.insert(
        a.job_id.clone(),
        JobHandle {
            commands: tx,
            cancel: cancel.clone(),
        },
    );
    let out = out.clone();
    std::thread::Builder::new()
        .name(format!("job-{}", a.job_id))
        .spawn(move || job::run(a, rx, out, threads, cancel))
        .expect("threads start");
}

fn run_whole(jobs: &mut BTreeMap<String, JobHandle>, r: v1::RunJob, out: &JobOut, threads: usize) {
    let Some(spec) = r.spec else { return };
    let (tx, _rx) = std::sync::mpsc::channel();
    let cancel = Arc::new(AtomicBool::new(false));
    jobs.insert(
        r.job_id.clone(),
        JobHandle {
            commands: tx,
            cancel: cancel.clone(),
        },
    );
    let control = out.control.clone();
    std::thread::spawn(move || {
        // With children: a Fast Downward job's time is in its reaped processes.
        let started = fast_downward::cpu_seconds_with_children();
        let body = match job::run_whole(spec, threads, cancel) {
            Ok(report_json) => W::JobDone(v1::JobDone {
                job_id: r.job_id,
                report_json,
                cpu_seconds: fast_downward::cpu_seconds_with_children() - started,
            }),
            Err(reason) => W::JobFailed(v1::JobFailed {
                job_id: r.job_id,
                reason,
            }),
        };
        control(v1::WorkerMessage { body: Some(body) });
    });
}

/// This machine's identity (see `plahx_coordinator::host_id`; the two must agree).
pub fn host_id() -> String {
    let boot = std::fs::read_to_string("/proc/sys/kernel/random/boot_id").unwrap_or_default();
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
    format!("{}@{}", boot.trim(), host.trim())
}
