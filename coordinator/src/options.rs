//! The coordinator's settings, independent of the command line that fills them.

use plahx_proto::grpc::Token;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

/// How the coordinator runs.
#[derive(Clone, Debug)]
pub struct CoordinatorOptions {
    /// Where the gRPC services listen (port 0: any free port).
    pub listen: SocketAddr,
    /// Journal directory (`jobs.jsonl`); none: nothing survives a restart.
    pub state_dir: Option<PathBuf>,
    /// The bearer token every RPC must carry; none: no authentication (loopback only).
    pub token: Option<Token>,
    /// Written with the bound address once the port is listening.
    pub ready_file: Option<PathBuf>,
    /// How often workers send a heartbeat.
    pub heartbeat: Duration,
    /// A worker silent for this long is lost (a stopped process).
    pub lease: Duration,
    /// How long a job waits for a first worker before it fails.
    pub worker_wait: Duration,
    /// The largest gRPC message accepted or sent.
    pub max_message_bytes: usize,
    /// Offer shared memory to workers on this host.
    pub shm: bool,
    /// The iceoryx2 prefix of this cluster's shared-memory resources (default: derived
    /// from the process id and start time).
    pub shm_prefix: Option<String>,
    /// How long shared-memory receivers (the coordinator's and, through the offer, the
    /// workers') poll before they sleep.
    pub shm_spin: Duration,
    /// Let an idle worker run unstarted searches of a busier one within a generation
    /// (results are the same either way; generations end sooner).
    pub steal: bool,
    /// A name for this cluster (zenoh keys, logs).
    pub cluster: String,
    /// Serve zenoh membership and events on this address (a router; port 0: any free
    /// port); none: off.
    pub zenoh_listen: Option<SocketAddr>,
    /// The translator of `Solve` requests (`plahx coordinator --llm …`), built on the first.
    pub translate: plahx_translate::TranslateConfig,
}

impl Default for CoordinatorOptions {
    fn default() -> Self {
        CoordinatorOptions {
            listen: SocketAddr::from(([127, 0, 0, 1], 50551)),
            state_dir: None,
            token: None,
            ready_file: None,
            heartbeat: Duration::from_millis(200),
            lease: Duration::from_secs(3),
            worker_wait: Duration::from_secs(30),
            max_message_bytes: 256 << 20,
            shm: true,
            shm_prefix: None,
            shm_spin: plahx_proto::shm::DEFAULT_SPIN,
            steal: true,
            cluster: "plahx".into(),
            zenoh_listen: None,
            translate: Default::default(),
        }
    }
}
