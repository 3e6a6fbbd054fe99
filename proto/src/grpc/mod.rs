//! gRPC pieces the coordinator, the workers and the clients share (tonic 0.14).
//!
//! - [`GrpcOptions`]: HTTP/2 keepalive, message-size limits and TCP_NODELAY in one place, so
//!   both ends agree;
//! - [`server`] and [`connect`]: a tonic server builder and a channel with those options;
//! - [`auth`]: the bearer token (read from a file), the server-side check that answers
//!   `UNAUTHENTICATED`, the client-side interceptor that attaches it, and the rule that refuses
//!   a non-loopback address without a token;
//! - [`listen`]: bind (port 0 allowed), then write the bound address to `--ready-file`
//!   atomically.
//!
//! tonic sets message-size limits on each generated server and client, not on the transport:
//! apply [`GrpcOptions::max_message_bytes`] on both ends, e.g.
//! `EchoServer::new(svc).max_decoding_message_size(opts.max_message_bytes).max_encoding_message_size(opts.max_message_bytes)`.
//! A message over the limit fails with `RESOURCE_EXHAUSTED` and never reaches the handler.

pub mod auth;
pub mod listen;
pub mod status;

pub use auth::{check_bind, AttachToken, AuthError, Token, TokenCheck};
pub use listen::{accepting, bind, read_ready_file, write_ready_file, BoundListener, ListenError};
pub use status::{error_class, job_error_status};

use std::time::Duration;
use tonic::service::interceptor::InterceptorLayer;
use tonic::transport::{Channel, Endpoint, Server};

/// Transport settings both ends use.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GrpcOptions {
    /// HTTP/2 PING period on an idle connection.
    pub keepalive_interval: Duration,
    /// A PING unanswered for this long closes the connection.
    pub keepalive_timeout: Duration,
    /// Largest encoded or decoded message, in bytes.
    pub max_message_bytes: usize,
    /// Timeout of establishing a connection (client side).
    pub connect_timeout: Duration,
    /// HTTP/2 flow-control window of one stream, in bytes. h2's default of 64 KiB makes a
    /// 64 KiB message wait for a WINDOW_UPDATE, one extra round trip per message.
    pub stream_window_bytes: u32,
    /// HTTP/2 flow-control window of a whole connection, in bytes.
    pub connection_window_bytes: u32,
    /// Largest HTTP/2 DATA frame each end accepts, in bytes. h2's default (16 KiB) cuts a
    /// 64 KiB message into five frames, each its own write and wake-up.
    pub max_frame_bytes: u32,
}

impl Default for GrpcOptions {
    /// 10 s keepalive with a 5 s timeout; 64 MiB messages (a ground task of a large IPC
    /// instance is tens of MiB of JSON); 5 s to connect; 2 MiB stream and 8 MiB connection
    /// windows; 1 MiB frames.
    fn default() -> Self {
        GrpcOptions {
            keepalive_interval: Duration::from_secs(10),
            keepalive_timeout: Duration::from_secs(5),
            max_message_bytes: 64 << 20,
            connect_timeout: Duration::from_secs(5),
            stream_window_bytes: 2 << 20,
            connection_window_bytes: 8 << 20,
            max_frame_bytes: 1 << 20,
        }
    }
}

/// The server type every PLAHX listener uses: tonic's server with the token check in front of
/// every service added to it.
pub type AuthServer =
    Server<tower_layer::Stack<InterceptorLayer<TokenCheck>, tower_layer::Identity>>;

/// A tonic server builder with keepalive and TCP_NODELAY on and `check` in front of every
/// service. Serve it with the [`BoundListener`] from [`bind`]:
/// `server(&opts, check).add_service(svc).serve_with_incoming_shutdown(listener.incoming, stop)`.
pub fn server(options: &GrpcOptions, check: TokenCheck) -> AuthServer {
    server_builder(options).layer(InterceptorLayer::new(check))
}

/// The tonic server builder [`server`] starts from: keepalive, windows and frame size from
/// `options`, no layer (for servers that check tokens per service). Accept its connections
/// through [`accepting`] or [`bind`]: `tcp_nodelay` here only covers listeners tonic binds.
pub fn server_builder(options: &GrpcOptions) -> Server {
    Server::builder()
        .tcp_nodelay(true)
        .http2_keepalive_interval(Some(options.keepalive_interval))
        .http2_keepalive_timeout(Some(options.keepalive_timeout))
        .initial_stream_window_size(options.stream_window_bytes)
        .initial_connection_window_size(options.connection_window_bytes)
        .max_frame_size(options.max_frame_bytes)
}

/// Connects to `url` (`http://HOST:PORT`) with keepalive (also while idle) and TCP_NODELAY.
pub async fn connect(url: &str, options: &GrpcOptions) -> Result<Channel, tonic::transport::Error> {
    endpoint(url, options)?.connect().await
}

/// The [`Endpoint`] [`connect`] uses, for callers that want `connect_lazy` or more settings.
pub fn endpoint(url: &str, options: &GrpcOptions) -> Result<Endpoint, tonic::transport::Error> {
    Ok(Endpoint::from_shared(url.to_string())?
        .tcp_nodelay(true)
        .connect_timeout(options.connect_timeout)
        .http2_keep_alive_interval(options.keepalive_interval)
        .keep_alive_timeout(options.keepalive_timeout)
        .keep_alive_while_idle(true)
        .initial_stream_window_size(options.stream_window_bytes)
        .initial_connection_window_size(options.connection_window_bytes)
        .max_frame_size(options.max_frame_bytes))
}
