//! `plahx transport-peer …` (hidden): the far end of a transport, run as a child process by
//! `plahx bench cluster` and by the integration tests, so that every measurement and test
//! crosses a real process boundary.
//!
//! Roles: `shm-echo` (iceoryx2 worker side: echoes each frame, an empty frame stops it),
//! `grpc-echo` (the `Echo` service behind the token check, on `--listen` with `--ready-file`),
//! `tcp-echo` (length-prefixed frames over a plain socket: the floor gRPC is compared with)
//! and `hold-token` (a zenoh client holding a worker's liveliness token). The socket roles stop
//! when their standard input closes, so a crashed parent leaves no child behind.
//!
//! [`Peer`] is the parent's handle: it spawns `plahx transport-peer ROLE …` with a piped stdin
//! and kills and reaps the child when dropped.

use super::Exit;
use clap::{Args, Subcommand};
use plahx_proto::bench::echo_server::{Echo, EchoServer};
use plahx_proto::bench::Frame;
use plahx_proto::bus::{Bus, BusConfig};
use plahx_proto::grpc::{self, GrpcOptions, Token, TokenCheck};
use plahx_proto::shm::{LinkId, ShmConfig, ShmLink, Side};
use std::io::{Read, Write};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::pin::Pin;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

#[derive(Args, Debug)]
pub struct PeerArgs {
    #[command(subcommand)]
    role: Role,
}

#[derive(Subcommand, Debug)]
enum Role {
    /// Worker side of a shared-memory link: echo every frame; an empty frame stops.
    ShmEcho {
        #[arg(long)]
        prefix: String,
        #[arg(long)]
        cluster: String,
        #[arg(long)]
        worker: String,
        /// Exit with an error when no frame came for this long (the parent is gone).
        #[arg(long, default_value_t = 30_000)]
        idle_timeout_ms: u64,
        /// Poll shared memory this long before sleeping in the listener.
        #[arg(long, default_value_t = 0)]
        spin_us: u64,
    },
    /// The gRPC `Echo` service on `--listen`; the bound address goes to `--ready-file`.
    GrpcEcho {
        #[arg(long, default_value = "127.0.0.1:0")]
        listen: SocketAddr,
        #[arg(long)]
        ready_file: PathBuf,
        #[arg(long)]
        token_file: Option<PathBuf>,
    },
    /// A TCP echo of length-prefixed frames on `--listen` (the benchmark's baseline).
    TcpEcho {
        #[arg(long, default_value = "127.0.0.1:0")]
        listen: SocketAddr,
        #[arg(long)]
        ready_file: PathBuf,
    },
    /// A zenoh client of the router at `--connect` holding worker `--name`'s token.
    HoldToken {
        #[arg(long)]
        connect: SocketAddr,
        #[arg(long)]
        cluster: String,
        #[arg(long)]
        name: String,
        /// The lease this session announces, in milliseconds.
        #[arg(long, default_value_t = 3000)]
        lease_ms: u64,
    },
}

pub fn run(args: PeerArgs) -> Exit {
    let result = match args.role {
        Role::ShmEcho {
            prefix,
            cluster,
            worker,
            idle_timeout_ms,
            spin_us,
        } => shm_echo(
            &prefix,
            &cluster,
            &worker,
            Duration::from_millis(idle_timeout_ms),
            Duration::from_micros(spin_us),
        ),
        Role::GrpcEcho {
            listen,
            ready_file,
            token_file,
        } => runtime(false)
            .and_then(|rt| rt.block_on(grpc_echo(listen, &ready_file, token_file.as_deref()))),
        Role::TcpEcho { listen, ready_file } => tcp_echo(listen, &ready_file),
        Role::HoldToken {
            connect,
            cluster,
            name,
            lease_ms,
        } => runtime(true).and_then(|rt| {
            rt.block_on(hold_token(
                connect,
                &cluster,
                &name,
                Duration::from_millis(lease_ms),
            ))
        }),
    };
    match result {
        Ok(()) => Exit::Success,
        Err(PeerError::Input(e)) => {
            eprintln!("error: {e}");
            Exit::InputError
        }
        Err(PeerError::Failed(e)) => {
            eprintln!("error: {e}");
            Exit::Failure
        }
    }
}

/// Bad arguments (exit 2) or a failure while running (exit 1).
enum PeerError {
    Input(String),
    Failed(String),
}

fn failed(e: impl std::fmt::Display) -> PeerError {
    PeerError::Failed(e.to_string())
}

/// A current-thread runtime (lowest latency for one connection), or a one-worker
/// multi-thread runtime where zenoh needs it (it refuses the current-thread scheduler).
fn runtime(multi_thread: bool) -> Result<tokio::runtime::Runtime, PeerError> {
    let mut builder = if multi_thread {
        let mut b = tokio::runtime::Builder::new_multi_thread();
        b.worker_threads(1);
        b
    } else {
        tokio::runtime::Builder::new_current_thread()
    };
    builder.enable_all().build().map_err(failed)
}

fn shm_echo(
    prefix: &str,
    cluster: &str,
    worker: &str,
    idle: Duration,
    spin: Duration,
) -> Result<(), PeerError> {
    let mut config = ShmConfig::new(prefix).map_err(|e| PeerError::Input(e.to_string()))?;
    config.spin_before_wait = spin;
    let id = LinkId::new(cluster, worker).map_err(|e| PeerError::Input(e.to_string()))?;
    let link = ShmLink::open(&config, &id, Side::Worker).map_err(failed)?;
    let (mut sender, mut receiver) = link.split();
    loop {
        // Echo straight from shared memory: no copy into a Vec on the way.
        let echoed = receiver
            .recv_with_timeout(idle, |frame| {
                (!frame.is_empty()).then(|| sender.send(frame))
            })
            .map_err(failed)?;
        match echoed {
            None => {
                return Err(failed(format!(
                    "no frame for {idle:?}: is the parent gone?"
                )))
            }
            Some(None) => return Ok(()),
            Some(Some(sent)) => sent.map_err(failed)?,
        }
    }
}

/// Echoes each request frame back on the response stream.
struct EchoService;

#[tonic::async_trait]
impl Echo for EchoService {
    type EchoStream =
        Pin<Box<dyn tokio_stream::Stream<Item = Result<Frame, tonic::Status>> + Send>>;

    async fn echo(
        &self,
        request: tonic::Request<tonic::Streaming<Frame>>,
    ) -> Result<tonic::Response<Self::EchoStream>, tonic::Status> {
        // The inbound stream is already a stream of frames: hand it back as the response.
        Ok(tonic::Response::new(Box::pin(request.into_inner())))
    }
}

async fn grpc_echo(
    listen: SocketAddr,
    ready_file: &Path,
    token_file: Option<&Path>,
) -> Result<(), PeerError> {
    let token = token_file
        .map(Token::from_file)
        .transpose()
        .map_err(|e| PeerError::Input(e.to_string()))?;
    let listener = grpc::bind(listen, token.as_ref(), Some(ready_file))
        .await
        .map_err(|e| match e {
            grpc::ListenError::Auth(e) => PeerError::Input(e.to_string()),
            e => failed(e),
        })?;
    let options = GrpcOptions::default();
    let echo = EchoServer::new(EchoService)
        .max_decoding_message_size(options.max_message_bytes)
        .max_encoding_message_size(options.max_message_bytes);
    grpc::server(&options, TokenCheck::new(token.as_ref()))
        .add_service(echo)
        .serve_with_incoming_shutdown(listener.incoming, stdin_closed())
        .await
        .map_err(failed)
}

/// Resolves when standard input reaches end of file (the parent closed it or died).
async fn stdin_closed() {
    let _ = tokio::task::spawn_blocking(|| {
        let mut sink = [0u8; 64];
        let mut stdin = std::io::stdin();
        while matches!(stdin.read(&mut sink), Ok(n) if n > 0) {}
    })
    .await;
}

fn tcp_echo(listen: SocketAddr, ready_file: &Path) -> Result<(), PeerError> {
    let listener = std::net::TcpListener::bind(listen).map_err(failed)?;
    let addr = listener.local_addr().map_err(failed)?;
    grpc::write_ready_file(ready_file, addr).map_err(failed)?;
    std::thread::spawn(|| {
        let mut sink = [0u8; 64];
        while matches!(std::io::stdin().read(&mut sink), Ok(n) if n > 0) {}
        std::process::exit(0);
    });
    let (mut stream, _) = listener.accept().map_err(failed)?;
    stream.set_nodelay(true).map_err(failed)?;
    let mut frame = Vec::new();
    loop {
        let mut len = [0u8; 4];
        if stream.read_exact(&mut len).is_err() {
            return Ok(()); // the parent closed the connection
        }
        frame.resize(u32::from_le_bytes(len) as usize, 0);
        stream.read_exact(&mut frame).map_err(failed)?;
        stream.write_all(&len).map_err(failed)?;
        stream.write_all(&frame).map_err(failed)?;
    }
}

async fn hold_token(
    connect: SocketAddr,
    cluster: &str,
    name: &str,
    lease: Duration,
) -> Result<(), PeerError> {
    let config = BusConfig::member(connect).with_lease(lease);
    let bus = Bus::open(&config, cluster).await.map_err(failed)?;
    let token = bus.declare_member(name).await.map_err(failed)?;
    stdin_closed().await;
    drop(token);
    bus.close().await.map_err(failed)
}

/// A `plahx transport-peer` child. Dropping it closes its stdin, kills it and reaps it.
pub struct Peer {
    child: Child,
}

impl Peer {
    /// Starts `plahx transport-peer ROLE ARGS…` (the running executable, so the bench and the
    /// tests always talk to the same build).
    pub fn spawn(role_and_args: &[&str]) -> std::io::Result<Peer> {
        let child = Command::new(std::env::current_exe()?)
            .arg("transport-peer")
            .args(role_and_args)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()?;
        Ok(Peer { child })
    }

    /// The child's process id (to signal it).
    pub fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    /// Sends `signal` (e.g. `libc::SIGKILL`) to the child.
    pub fn signal(&self, signal: i32) {
        // SAFETY: kill(2) on our own child's pid; a stale pid is harmless while unreaped.
        unsafe {
            libc::kill(self.pid(), signal);
        }
    }

    /// Waits for the child to exit by itself, up to `timeout`.
    pub fn wait_timeout(&mut self, timeout: Duration) -> Option<std::process::ExitStatus> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            if let Ok(Some(status)) = self.child.try_wait() {
                return Some(status);
            }
            if std::time::Instant::now() >= deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        drop(self.child.stdin.take());
        if self.wait_timeout(Duration::from_millis(500)).is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}
