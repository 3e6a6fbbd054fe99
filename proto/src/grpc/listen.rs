//! Listening with a free port and a ready file.
//!
//! `--listen 127.0.0.1:0` lets the kernel pick a free port; the process then writes the bound
//! address (`IP:PORT` and a newline) to `--ready-file` once the socket listens, so whoever
//! started it (a test, `plahx cluster`) connects without guessing or retrying on a port race.
//! The file appears atomically (written beside it, then renamed), so a reader never sees it
//! half-written.

use super::auth::{check_bind, AuthError, Token};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tonic::transport::server::TcpIncoming;

/// Errors of binding and of the ready file.
#[derive(Debug, thiserror::Error)]
pub enum ListenError {
    #[error(transparent)]
    Auth(#[from] AuthError),
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        addr: SocketAddr,
        source: std::io::Error,
    },
    #[error("ready file {path}: {source}")]
    ReadyFile {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("ready file {path}: {content:?} is not an address")]
    BadReadyFile { path: PathBuf, content: String },
    #[error("ready file {path} did not appear within {timeout:?}")]
    ReadyTimeout { path: PathBuf, timeout: Duration },
}

/// A listening socket ready for `serve_with_incoming_shutdown`.
pub struct BoundListener {
    /// The address the kernel bound (the real port when 0 was asked for).
    pub addr: SocketAddr,
    /// Accepted connections, with TCP_NODELAY set on each.
    pub incoming: TcpIncoming,
}

/// Checks the loopback rule ([`check_bind`]), binds `addr`, and once the socket listens
/// writes the bound address to `ready_file` (when given).
pub async fn bind(
    addr: SocketAddr,
    token: Option<&Token>,
    ready_file: Option<&Path>,
) -> Result<BoundListener, ListenError> {
    check_bind(addr, token)?;
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .map_err(|source| ListenError::Bind { addr, source })?;
    let bound = listener
        .local_addr()
        .map_err(|source| ListenError::Bind { addr, source })?;
    if let Some(path) = ready_file {
        write_ready_file(path, bound)?;
    }
    Ok(BoundListener {
        addr: bound,
        incoming: accepting(listener),
    })
}

/// The connections `listener` accepts, each with TCP_NODELAY: without it, Nagle holds small
/// response frames until the peer's delayed ACK (about 40 ms each).
pub fn accepting(listener: tokio::net::TcpListener) -> TcpIncoming {
    TcpIncoming::from(listener).with_nodelay(Some(true))
}

/// Writes `addr` to `path` atomically (a temporary file in the same directory, then rename).
pub fn write_ready_file(path: &Path, addr: SocketAddr) -> Result<(), ListenError> {
    let err = |source| ListenError::ReadyFile {
        path: path.to_path_buf(),
        source,
    };
    let mut tmp_name = path.file_name().unwrap_or_default().to_os_string();
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    std::fs::write(&tmp, format!("{addr}\n")).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(err)
}

/// Waits until `path` exists and holds an address (what a starter does after spawning a
/// process with `--ready-file`). Polls every 5 ms.
///
/// ```
/// # let dir = tempfile::tempdir().unwrap();
/// use plahx_proto::grpc::listen::{read_ready_file, write_ready_file};
/// use std::time::Duration;
/// let path = dir.path().join("ready");
/// write_ready_file(&path, "127.0.0.1:4567".parse().unwrap()).unwrap();
/// let addr = read_ready_file(&path, Duration::from_secs(1)).unwrap();
/// assert_eq!(addr.port(), 4567);
/// ```
pub fn read_ready_file(path: &Path, timeout: Duration) -> Result<SocketAddr, ListenError> {
    let deadline = Instant::now() + timeout;
    loop {
        match std::fs::read_to_string(path) {
            Ok(content) => {
                return content
                    .trim()
                    .parse()
                    .map_err(|_| ListenError::BadReadyFile {
                        path: path.to_path_buf(),
                        content,
                    })
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => {
                return Err(ListenError::ReadyFile {
                    path: path.to_path_buf(),
                    source,
                })
            }
        }
        if Instant::now() >= deadline {
            return Err(ListenError::ReadyTimeout {
                path: path.to_path_buf(),
                timeout,
            });
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}
