//! `plahx coordinator` and `plahx worker`: the two cluster daemons.

use super::Exit;
use clap::Args;
use plahx_coordinator::CoordinatorOptions;
use plahx_proto::grpc::{check_bind, Token};
use plahx_worker::WorkerOptions;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

#[derive(Args, Debug)]
#[command(after_help = "\
The coordinator grounds each submitted task once, places its islands on the workers, owns \
f_global, the archive and termination, and validates every plan a worker reports. Clients \
(`plahx plan --cluster URL`, `plahx solve --cluster URL`, `plahx watch URL`) use the same port.

A task in words (`plahx solve --cluster`) is translated here, by the model the translation \
flags below choose (loaded on the first solve), and each checked Z is planned as a job on \
the workers. A request may set only --shots, --temperature, --max-tokens, --no-grammar, \
--repair and --fewer-facts; the flags here are their defaults.

Listening beyond 127.0.0.1 needs --token-file; give the same file to workers and clients.")]
pub struct CoordinatorArgs {
    /// Address to listen on; port 0 picks a free port (see --ready-file).
    #[arg(long, default_value = "127.0.0.1:50551", value_name = "ADDR")]
    listen: SocketAddr,
    /// Journal jobs and archived plans here; a restarted coordinator does not run a finished
    /// job again.
    #[arg(long, value_name = "DIR")]
    state_dir: Option<PathBuf>,
    /// File whose first line is the token every worker and client must present.
    #[arg(long, value_name = "FILE")]
    token_file: Option<PathBuf>,
    /// Write the bound address (HOST:PORT) to FILE once the port is listening.
    #[arg(long, value_name = "FILE")]
    ready_file: Option<PathBuf>,
    /// A worker silent this long is lost and its islands move (milliseconds).
    #[arg(long, default_value_t = 3000, value_name = "MS")]
    lease_ms: u64,
    /// Worker heartbeat period (milliseconds).
    #[arg(long, default_value_t = 200, value_name = "MS")]
    heartbeat_ms: u64,
    /// How long a job waits for a first worker (seconds).
    #[arg(long, default_value_t = 30.0, value_name = "S")]
    worker_wait: f64,
    /// The largest gRPC message accepted or sent (MiB); a larger task or report is refused
    /// with OUT_OF_RANGE and the coordinator goes on.
    #[arg(long, default_value_t = 256, value_name = "MIB",
          value_parser = clap::value_parser!(u64).range(1..=4095))]
    max_message_mib: u64,
    /// Never offer shared memory to workers on this host.
    #[arg(long)]
    no_shm: bool,
    /// iceoryx2 prefix of this cluster's shared-memory resources (one per cluster).
    #[arg(long, value_name = "PREFIX")]
    shm_prefix: Option<String>,
    /// How long a shared-memory receiver (here and on the workers) polls for the next frame
    /// before it sleeps (µs; 0: sleep at once). An answer within it skips a wake-up.
    #[arg(long, default_value_t = plahx_proto::shm::DEFAULT_SPIN.as_micros() as u64,
          value_name = "US", value_parser = clap::value_parser!(u64).range(0..=100_000))]
    shm_spin_us: u64,
    /// Do not let an idle worker run a busier one's unstarted searches within a generation
    /// (the same results either way; with it, generations wait for the slowest worker).
    #[arg(long)]
    no_steal: bool,
    /// A name for this cluster (zenoh keys, logs).
    #[arg(long, default_value = "plahx", value_name = "NAME")]
    cluster: String,
    /// Serve zenoh membership (workers' liveliness tokens) and run events on this address
    /// (a zenoh router; port 0 picks a free one); `plahx watch zenoh/ADDR` follows them.
    /// Off when absent.
    #[arg(long, value_name = "ADDR")]
    zenoh: Option<SocketAddr>,
    #[command(flatten)]
    llm: super::llm::LlmFlags,
}

#[derive(Args, Debug)]
#[command(after_help = "\
A worker joins the coordinator, receives the ground task once per job, and runs the \
generations of the islands placed on it. It reconnects with backoff when the coordinator \
goes away; a wrong token or another protocol version ends it with exit code 2.")]
pub struct WorkerArgs {
    /// The coordinator's URL.
    #[arg(long, default_value = "http://127.0.0.1:50551", value_name = "URL")]
    coordinator: String,
    /// Threads for local searches [default: all cores].
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// How generation messages travel: shm (iceoryx2, same host only), grpc, or auto (shm
    /// when on the coordinator's host).
    #[arg(long, default_value = "auto", value_parser = ["auto", "grpc", "shm"])]
    transport: String,
    /// File whose first line is the cluster's token.
    #[arg(long, value_name = "FILE")]
    token_file: Option<PathBuf>,
    /// A name for logs and reports [default: the process id].
    #[arg(long, value_name = "NAME")]
    name: Option<String>,
    /// Fast Downward's driver for fd-* jobs [default: $FAST_DOWNWARD, else the
    /// up-fast-downward Python package].
    #[arg(long, value_name = "PATH")]
    fast_downward: Option<PathBuf>,
}

/// The token of `--token-file` (none without the flag); a bad file is an input error, printed.
pub fn token(file: &Option<PathBuf>) -> Result<Option<Token>, Exit> {
    match file {
        Some(f) => Token::from_file(f).map(Some).map_err(|e| {
            eprintln!("error: {e}");
            Exit::InputError
        }),
        None => Ok(None),
    }
}

/// Resolves on Ctrl-C or SIGTERM.
pub async fn stop_signal() {
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        _ = term => {}
    }
}

pub fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("the tokio runtime starts")
}

pub fn coordinator(a: CoordinatorArgs) -> Exit {
    let token = match token(&a.token_file) {
        Ok(t) => t,
        Err(e) => return e,
    };
    if let Err(e) = check_bind(a.listen, token.as_ref()) {
        eprintln!("error: {e}");
        return Exit::InputError;
    }
    let translate = match a.llm.config(None) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::InputError;
        }
    };
    let options = CoordinatorOptions {
        listen: a.listen,
        state_dir: a.state_dir,
        token,
        ready_file: a.ready_file,
        heartbeat: Duration::from_millis(a.heartbeat_ms.max(10)),
        lease: Duration::from_millis(a.lease_ms.max(50)),
        worker_wait: Duration::from_secs_f64(a.worker_wait.max(0.0)),
        max_message_bytes: (a.max_message_mib as usize) << 20,
        shm: !a.no_shm,
        shm_prefix: a.shm_prefix,
        shm_spin: Duration::from_micros(a.shm_spin_us),
        steal: !a.no_steal,
        cluster: a.cluster,
        zenoh_listen: a.zenoh,
        translate,
    };
    match runtime().block_on(plahx_coordinator::serve(options, stop_signal())) {
        Ok(()) => Exit::Success,
        Err(e) => {
            eprintln!("error: {e}");
            match e {
                plahx_coordinator::ServeError::Config(_)
                | plahx_coordinator::ServeError::Refused(_)
                | plahx_coordinator::ServeError::ZenohRefused(_) => Exit::InputError,
                _ => Exit::Failure,
            }
        }
    }
}

pub fn worker(a: WorkerArgs) -> Exit {
    if let Some(fd) = &a.fast_downward {
        if !fd.is_file() {
            eprintln!("error: --fast-downward {}: no such file", fd.display());
            return Exit::InputError;
        }
        // Read by the job threads (plahx_worker::fast_downward::locate); set before any start.
        std::env::set_var("FAST_DOWNWARD", fd);
    }
    let token = match token(&a.token_file) {
        Ok(t) => t,
        Err(e) => return e,
    };
    let defaults = WorkerOptions::default();
    let options = WorkerOptions {
        coordinator: a.coordinator,
        threads: a.threads.unwrap_or(defaults.threads).max(1),
        transport: a.transport,
        token,
        name: a
            .name
            .unwrap_or_else(|| format!("pid{}", std::process::id())),
        ..defaults
    };
    match runtime().block_on(plahx_worker::run(options, stop_signal())) {
        Ok(()) => Exit::Success,
        Err(e) => {
            eprintln!("error: {e}");
            Exit::InputError
        }
    }
}
