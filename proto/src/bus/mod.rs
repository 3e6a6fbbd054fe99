//! zenoh for membership and run events.
//!
//! Topology: the coordinator's session is a zenoh *router* listening on one explicit TCP
//! endpoint; workers and `plahx watch` are *clients* connecting to it. Nothing is discovered:
//! multicast scouting is off unless [`BusConfig::with_multicast_scouting`] asks for it, and
//! gossip is off (clients do not gossip, and a star has no one to gossip with). The config is
//! built in code from zenoh's defaults; no file or environment variable is read.
//!
//! Key expressions (`<cluster>`, `<name>` and `<run>` are [`check_name`]d):
//! - `plahx/<cluster>/workers/<name>`: a worker's liveliness token ([`membership`]);
//! - `plahx/<cluster>/runs/<run>/events`: JSON run events ([`events`]).
//!
//! Runtime: zenoh runs on tokio and refuses tokio's current-thread scheduler; call these
//! functions from a multi-thread runtime (one worker thread is enough).
//!
//! Failure detection: a process that dies closes its TCP connection (the kernel does it even
//! after SIGKILL), and the router drops its tokens at once. A process that stops answering
//! without closing (SIGSTOP, a hung host) is dropped when its *lease* runs out: each side
//! announces a lease and sends keep-alives four times per lease, and the other side closes
//! the session after a lease without traffic. [`BusConfig::with_lease`] sets it (zenoh's
//! default is 10 s; ours is 3 s).

pub mod events;
pub mod membership;

pub use events::{EventPublisher, EventSubscriber, RunEvent};
pub use membership::{MemberToken, MembershipEvent, MembershipWatch};

use std::net::SocketAddr;
use std::time::Duration;

/// Errors of the bus.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    #[error("invalid {what} {name:?}: use 1 to 64 letters, digits, '_', '-' or '.'")]
    InvalidName { what: &'static str, name: String },
    #[error("zenoh config {key}: {detail}")]
    Config { key: &'static str, detail: String },
    #[error("zenoh: {what}: {detail}")]
    Zenoh { what: &'static str, detail: String },
    #[error("event on {key} is not valid JSON for its type: {source}")]
    BadEvent {
        key: String,
        source: serde_json::Error,
    },
}

impl BusError {
    pub(crate) fn zenoh(what: &'static str, e: impl std::fmt::Display) -> Self {
        BusError::Zenoh {
            what,
            detail: e.to_string(),
        }
    }
}

/// Checks a cluster, worker or run name for use inside a key expression (no `/`, `*`, `$`,
/// `?`, `#`, which zenoh gives meaning to).
///
/// ```
/// use plahx_proto::bus::check_name;
/// assert!(check_name("worker", "w-1.a_b").is_ok());
/// assert!(check_name("worker", "w/1").is_err());
/// assert!(check_name("worker", "*").is_err());
/// ```
pub fn check_name(what: &'static str, name: &str) -> Result<(), BusError> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'));
    if ok {
        Ok(())
    } else {
        Err(BusError::InvalidName {
            what,
            name: name.to_string(),
        })
    }
}

/// The role of a session in the star.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Role {
    /// The coordinator: a router listening on its endpoint.
    Router { listen: SocketAddr },
    /// A worker or a watcher: a client of the coordinator's router.
    Client { connect: SocketAddr },
}

/// How to open a zenoh session. Build it with [`BusConfig::coordinator`] or
/// [`BusConfig::member`].
///
/// ```
/// use plahx_proto::bus::BusConfig;
/// use std::time::Duration;
/// let c = BusConfig::member("127.0.0.1:7447".parse().unwrap()).with_lease(Duration::from_secs(1));
/// let z = c.to_zenoh().unwrap();
/// assert_eq!(z.get_json("mode").unwrap(), "\"client\"");
/// assert_eq!(z.get_json("connect/endpoints").unwrap(), "[\"tcp/127.0.0.1:7447\"]");
/// assert_eq!(z.get_json("scouting/multicast/enabled").unwrap(), "false");
/// assert_eq!(z.get_json("transport/link/tx/lease").unwrap(), "1000");
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BusConfig {
    role: Role,
    lease: Duration,
    multicast_scouting: bool,
}

/// Our default lease: a stopped process is noticed within about 3 s.
pub const DEFAULT_LEASE: Duration = Duration::from_secs(3);

impl BusConfig {
    /// The coordinator's session: a router listening on `listen` (`127.0.0.1:PORT` on one
    /// host; a port of 0 is replaced by a free one when the session opens).
    pub fn coordinator(listen: SocketAddr) -> Self {
        BusConfig {
            role: Role::Router { listen },
            lease: DEFAULT_LEASE,
            multicast_scouting: false,
        }
    }

    /// A worker's or watcher's session: a client of the router at `connect`.
    pub fn member(connect: SocketAddr) -> Self {
        BusConfig {
            role: Role::Client { connect },
            lease: DEFAULT_LEASE,
            multicast_scouting: false,
        }
    }

    /// The lease this session announces: peers drop it after this long without traffic
    /// (at least 100 ms). Keep-alives go out four times per lease.
    pub fn with_lease(mut self, lease: Duration) -> Self {
        self.lease = lease.max(Duration::from_millis(100));
        self
    }

    /// Turns multicast scouting on (off by default: it sends UDP multicast on every interface).
    pub fn with_multicast_scouting(mut self, on: bool) -> Self {
        self.multicast_scouting = on;
        self
    }

    /// The lease this session announces.
    pub fn lease(&self) -> Duration {
        self.lease
    }

    /// The zenoh config: zenoh's built-in defaults with every setting that matters here set
    /// explicitly (nothing read from files or the environment).
    pub fn to_zenoh(&self) -> Result<zenoh::Config, BusError> {
        let mut config = zenoh::Config::default();
        let mut set = |key: &'static str, value: String| {
            config
                .insert_json5(key, &value)
                .map_err(|e| BusError::Config {
                    key,
                    detail: e.to_string(),
                })
        };
        let endpoint = |addr: &SocketAddr| format!("[\"tcp/{addr}\"]");
        match &self.role {
            Role::Router { listen } => {
                set("mode", "\"router\"".into())?;
                set("listen/endpoints", endpoint(listen))?;
                set("connect/endpoints", "[]".into())?;
            }
            Role::Client { connect } => {
                set("mode", "\"client\"".into())?;
                set("listen/endpoints", "[]".into())?;
                set("connect/endpoints", endpoint(connect))?;
            }
        }
        set(
            "scouting/multicast/enabled",
            self.multicast_scouting.to_string(),
        )?;
        set("scouting/gossip/enabled", "false".into())?;
        set(
            "transport/link/tx/lease",
            self.lease.as_millis().to_string(),
        )?;
        set("transport/link/tx/keep_alive", "4".into())?;
        // Plugins and the admin space are not used; keep them off explicitly.
        set("plugins_loading/enabled", "false".into())?;
        Ok(config)
    }
}

/// An open zenoh session and the cluster it belongs to.
pub struct Bus {
    session: zenoh::Session,
    cluster: String,
    listen: Option<SocketAddr>,
}

impl Bus {
    /// Opens a session for `cluster`. A coordinator asked for port 0 gets a free loopback port
    /// (retrying if another process takes it first); [`Bus::listen_addr`] tells which.
    pub async fn open(config: &BusConfig, cluster: &str) -> Result<Bus, BusError> {
        check_name("cluster", cluster)?;
        let mut config = config.clone();
        // Port 0: we pick a free port ourselves, since zenoh's stable API does not tell which
        // port it bound.
        let pick_port = matches!(config.role, Role::Router { listen } if listen.port() == 0);
        let mut attempts = 0;
        loop {
            let listen = match &mut config.role {
                Role::Router { listen } => {
                    if pick_port {
                        *listen = SocketAddr::new(listen.ip(), free_port(listen.ip())?);
                    }
                    Some(*listen)
                }
                Role::Client { .. } => None,
            };
            match zenoh::open(config.to_zenoh()?).await {
                Ok(session) => {
                    return Ok(Bus {
                        session,
                        cluster: cluster.to_string(),
                        listen,
                    })
                }
                // The free port can be taken between our probe and zenoh's bind: try another.
                Err(e) if pick_port && attempts < 5 => {
                    tracing::debug!("zenoh router could not listen on {listen:?}: {e}; retrying");
                    attempts += 1;
                }
                Err(e) => return Err(BusError::zenoh("open session", e)),
            }
        }
    }

    /// The address the coordinator's router listens on (`None` for a client).
    pub fn listen_addr(&self) -> Option<SocketAddr> {
        self.listen
    }

    /// The cluster this session belongs to.
    pub fn cluster(&self) -> &str {
        &self.cluster
    }

    /// The zenoh session, for anything these helpers do not cover.
    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }

    /// Closes the session: tokens are undeclared and peers see them leave at once.
    pub async fn close(self) -> Result<(), BusError> {
        self.session
            .close()
            .await
            .map_err(|e| BusError::zenoh("close session", e))
    }
}

/// A port nobody listens on right now (bind port 0, read it, release it).
fn free_port(ip: std::net::IpAddr) -> Result<u16, BusError> {
    std::net::TcpListener::bind((ip, 0))
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| BusError::zenoh("find a free port", e))
}
