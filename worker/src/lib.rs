//! The PLAHX worker: joins a coordinator, receives the ground task once per job, and runs the
//! generations of the islands placed on it (`plahx_core::plahx::Island::evolve`, on a rayon
//! pool), exactly as the in-process planner does; or runs a whole job when asked. It
//! reconnects with backoff when the coordinator goes away.
//!
//! Modules: [`job`] (a job's islands on one thread), [`lending`] (the searches a step can
//! lend to an idle worker), [`shm`] (the shared-memory data path
//! and the merge of both inbound channels), [`fast_downward`] (whole jobs of Fast Downward
//! planners).

pub mod fast_downward;
pub mod job;
pub mod lending;
pub mod shm;

use job::{JobCommand, JobOut};
use plahx_proto::grpc::{AttachToken, Token};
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
use tonic::transport::Channel;

/// How the worker runs.
#[derive(Clone, Debug)]
pub struct WorkerOptions {
    /// The coordinator's URL, e.g. `http://127.0.0.1:50551`.
    pub coordinator: String,
    pub threads: usize,
    /// "auto" (shared memory when on the coordinator's host), "grpc" or "shm".
    pub transport: String,
    pub token: Option<Token>,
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

/// A gRPC channel to `url` with the cluster's transport settings.
pub async fn connect(url: &str) -> Result<Channel, SessionError> {
    let grpc = plahx_proto::grpc::GrpcOptions {
        connect_timeout: Duration::from_secs(3),
        keepalive_interval: Duration::from_secs(5),
        keepalive_timeout: Duration::from_secs(10),
        ..Default::default()
    };
    plahx_proto::grpc::endpoint(url, &grpc)
        .map_err(|_| SessionError::Url(url.to_string()))?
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
    lender: Arc<lending::Lender>,
}

/// One connection to the coordinator, from `Join` to the end of its stream.
async fn session(
    options: &WorkerOptions,
    leaving: Arc<tokio::sync::Notify>,
) -> Result<(), SessionError> {
    let channel = connect(&options.coordinator).await?;
    let token = AttachToken::new(options.token.as_ref());
    let mut client = ClusterClient::with_interceptor(channel, token)
        .max_decoding_message_size(options.max_message_bytes)
        .max_encoding_message_size(options.max_message_bytes);
    let reply = client
        .join(v1::JoinRequest {
            protocol_version: PROTOCOL_VERSION,
            name: options.name.clone(),
            host_id: plahx_proto::host::HostId::current().to_string(),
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
    let link = open_shm(&reply, &id);
    let data: Arc<dyn Fn(v1::WorkerMessage) + Send + Sync> = match &link {
        Some(link) => {
            let sender = link.sender.clone();
            let control = control.clone();
            Arc::new(move |m| {
                if !shm::send(&sender, &m) {
                    control(m)
                }
            })
        }
        None => control.clone(),
    };
    let mut shm_frames = link.map(|l| l.frames);
    let out = JobOut { data, control };
    let heartbeat = tokio::spawn(heartbeats(
        out_tx.clone(),
        Duration::from_millis(reply.heartbeat_ms.max(20) as u64),
    ));
    let mut jobs: BTreeMap<String, JobHandle> = BTreeMap::new();
    // Dropped with the session: the token goes, and the coordinator sees the worker leave.
    let membership = tokio::spawn(declare_member(reply.clone(), id.clone()));
    let mut order = shm::Resequencer::default();
    let result = 'session: loop {
        let msg = tokio::select! {
            m = inbound.message() => match m {
                Ok(Some(m)) => m,
                Ok(None) => break Err(SessionError::Ended),
                Err(s) => break Err(SessionError::Stream(s)),
            },
            frame = next_frame(&mut shm_frames) => match frame {
                Some(m) => m,
                None => continue,
            },
        };
        for msg in order.push(msg) {
            if let Some(end) = handle(&mut jobs, msg, &out, options.threads) {
                break 'session end;
            }
        }
    };
    drop(shm_frames);
    membership.abort();
    drop(membership);
    heartbeat.abort();
    for (_, j) in jobs {
        j.cancel.store(true, Ordering::SeqCst);
        let _ = j.commands.send(JobCommand::End);
    }
    result
}

/// This worker's zenoh liveliness token (with its session), when the coordinator serves
/// zenoh; held for the session, dropped (and seen leaving) when it ends.
async fn declare_member(
    reply: v1::JoinReply,
    id: String,
) -> Option<(plahx_proto::bus::Bus, plahx_proto::bus::MemberToken)> {
    if reply.zenoh_endpoint.is_empty() {
        return None;
    }
    let declared = async {
        let addr: std::net::SocketAddr = reply
            .zenoh_endpoint
            .parse()
            .map_err(|e| format!("endpoint {}: {e}", reply.zenoh_endpoint))?;
        let lease = Duration::from_millis(reply.lease_ms.max(100) as u64);
        let config = plahx_proto::bus::BusConfig::member(addr).with_lease(lease);
        let bus = plahx_proto::bus::Bus::open(&config, &reply.cluster)
            .await
            .map_err(|e| e.to_string())?;
        let token = bus.declare_member(&id).await.map_err(|e| e.to_string())?;
        Ok::<_, String>((bus, token))
    };
    match declared.await {
        Ok(member) => Some(member),
        Err(e) => {
            tracing::warn!("zenoh membership unavailable (gRPC heartbeats still count): {e}");
            None
        }
    }
}

/// The link the coordinator offered, if any; a link that cannot be opened leaves the data
/// on gRPC (the coordinator falls back the same way).
fn open_shm(reply: &v1::JoinReply, id: &str) -> Option<shm::WorkerLink> {
    let offer = reply.shm.as_ref().filter(|_| reply.transport == "shm")?;
    match shm::open(offer, &reply.cluster, id) {
        Ok(link) => Some(link),
        Err(e) => {
            tracing::warn!("shared memory unavailable, generation messages go over gRPC: {e}");
            None
        }
    }
}

/// The next message from shared memory; pending forever without a link. `None`: a frame
/// that was not a message (logged), or the link ended (then it is closed).
async fn next_frame(
    frames: &mut Option<plahx_proto::shm::AsyncShmReceiver>,
) -> Option<v1::CoordinatorMessage> {
    let Some(receiver) = frames.as_mut() else {
        return std::future::pending().await;
    };
    match receiver
        .recv_with(|b: &[u8]| <v1::CoordinatorMessage as prost::Message>::decode(b))
        .await
    {
        Some(Ok(Ok(m))) => Some(m),
        Some(Ok(Err(e))) => {
            tracing::warn!("undecodable shared-memory frame: {e}");
            None
        }
        Some(Err(e)) => {
            tracing::warn!("shared memory: {e}");
            None
        }
        None => {
            tracing::warn!("the shared-memory link closed; the session goes on over gRPC");
            *frames = None;
            None
        }
    }
}

/// Handles one coordinator message in order; `Some` ends the session.
fn handle(
    jobs: &mut BTreeMap<String, JobHandle>,
    msg: v1::CoordinatorMessage,
    out: &JobOut,
    threads: usize,
) -> Option<Result<(), SessionError>> {
    match msg.body {
        Some(C::Assign(a)) => assign(jobs, a, out, threads),
        Some(C::Step(s)) => match jobs.get(&s.job_id) {
            Some(j) => {
                let _ = j.commands.send(JobCommand::Step(s));
            }
            None => {
                tracing::warn!(job = %s.job_id, "step for a job this worker does not hold")
            }
        },
        Some(C::Steal(s)) => lend(jobs, s, out),
        Some(C::Lend(l)) => forward(jobs, &l.job_id.clone(), JobCommand::Borrowed(l)),
        Some(C::Returned(r)) => forward(jobs, &r.job_id.clone(), JobCommand::Returned(r)),
        Some(C::Reclaim(r)) => forward(jobs, &r.job_id.clone(), JobCommand::Reclaim(r)),
        Some(C::EndJob(e)) => {
            if let Some(j) = jobs.remove(&e.job_id) {
                j.cancel.store(true, Ordering::SeqCst);
                let _ = j.commands.send(JobCommand::End);
            }
        }
        Some(C::RunJob(r)) => run_whole(jobs, r, out, threads),
        Some(C::Pong(_)) | Some(C::Heartbeat(_)) => {}
        Some(C::Shutdown(s)) => {
            tracing::warn!("the coordinator ended this session: {}", s.reason);
            return Some(Ok(()));
        }
        None => {}
    }
    None
}

/// Hands a command to the job's thread, if this worker holds the job.
fn forward(jobs: &BTreeMap<String, JobHandle>, job: &str, command: JobCommand) {
    if let Some(j) = jobs.get(job) {
        let _ = j.commands.send(command);
    }
}

/// Answers a `Steal` with the searches the job's open step can spare, straight from the
/// session (the job thread is busy searching): none if the step is closed or the job is not
/// here; later, from the job thread, if the step is not open yet.
fn lend(jobs: &BTreeMap<String, JobHandle>, s: v1::Steal, out: &JobOut) {
    let loan = match jobs.get(&s.job_id) {
        Some(j) => j.lender.lend(s.generation, &s.thief),
        None => Some(lending::Loan::default()),
    };
    if let Some(loan) = loan {
        (out.data)(lending::lend_message(
            &s.job_id,
            s.generation,
            &s.thief,
            loan,
        ));
    }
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
    let lender = Arc::new(lending::Lender::default());
    jobs.insert(
        a.job_id.clone(),
        JobHandle {
            commands: tx,
            cancel: cancel.clone(),
            lender: lender.clone(),
        },
    );
    let out = out.clone();
    std::thread::Builder::new()
        .name(format!("job-{}", a.job_id))
        .spawn(move || job::run(a, rx, out, threads, cancel, lender))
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
            lender: Arc::default(),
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
