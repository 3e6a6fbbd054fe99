//! The bearer token of a cluster, and the loopback-only rule.
//!
//! Every RPC carries `authorization: Bearer <token>`; a server started with a token answers a
//! missing or different one with `UNAUTHENTICATED` before any handler runs. A server may only
//! listen beyond loopback when it has a token. The token is a line of text in a file
//! (`--token-file`), so it never shows up in `ps` or in shell history.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tonic::metadata::{Ascii, MetadataValue};
use tonic::service::Interceptor;
use tonic::{Request, Status};

/// Errors of the token and the bind rule.
#[derive(Debug, thiserror::Error)]
pub enum AuthError {
    #[error("token file {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("token file {path}: {reason}")]
    Invalid { path: PathBuf, reason: &'static str },
    #[error(
        "refusing to listen on {addr} without --token-file: anyone who can reach that address \
         could join the cluster or submit jobs. Listen on 127.0.0.1 (the default), or pass \
         --token-file FILE (the same file on every coordinator, worker and client)"
    )]
    NonLoopbackWithoutToken { addr: SocketAddr },
}

/// A shared secret. Its `Debug` output does not show it.
#[derive(Clone, PartialEq, Eq)]
pub struct Token(String);

impl std::fmt::Debug for Token {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Token(..)")
    }
}

impl Token {
    /// The first line of `path`, trimmed. It must be non-empty visible ASCII (it travels in an
    /// HTTP/2 header). A file others can read is accepted with a warning.
    pub fn from_file(path: &Path) -> Result<Self, AuthError> {
        let text = std::fs::read_to_string(path).map_err(|source| AuthError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        warn_if_readable_by_others(path);
        let line = text.lines().next().unwrap_or("").trim();
        Token::new(line).map_err(|reason| AuthError::Invalid {
            path: path.to_path_buf(),
            reason,
        })
    }

    /// A token from text (tests, or a token generated in memory).
    ///
    /// ```
    /// use plahx_proto::grpc::Token;
    /// assert!(Token::new("s3cret-token").is_ok());
    /// assert!(Token::new("").is_err());
    /// assert!(Token::new("two words").is_err());
    /// ```
    pub fn new(text: &str) -> Result<Self, &'static str> {
        if text.is_empty() {
            return Err("the token is empty");
        }
        if !text.bytes().all(|b| b.is_ascii_graphic()) {
            return Err("the token must be visible ASCII without spaces");
        }
        Ok(Token(text.to_string()))
    }

    fn header_value(&self) -> MetadataValue<Ascii> {
        format!("Bearer {}", self.0)
            .parse()
            .expect("visible ASCII is a valid header value")
    }
}

fn warn_if_readable_by_others(path: &Path) {
    use std::os::unix::fs::PermissionsExt;
    if let Ok(meta) = std::fs::metadata(path) {
        if meta.permissions().mode() & 0o077 != 0 {
            tracing::warn!(
                "token file {} is readable by other users (chmod 600 it)",
                path.display()
            );
        }
    }
}

/// The rule of the loopback default: an address other than loopback needs a token.
///
/// ```
/// use plahx_proto::grpc::{check_bind, Token};
/// let token = Token::new("t0ken").unwrap();
/// assert!(check_bind("127.0.0.1:0".parse().unwrap(), None).is_ok());
/// assert!(check_bind("[::1]:7000".parse().unwrap(), None).is_ok());
/// assert!(check_bind("0.0.0.0:7000".parse().unwrap(), None).is_err());
/// assert!(check_bind("0.0.0.0:7000".parse().unwrap(), Some(&token)).is_ok());
/// ```
pub fn check_bind(addr: SocketAddr, token: Option<&Token>) -> Result<(), AuthError> {
    if addr.ip().is_loopback() || token.is_some() {
        Ok(())
    } else {
        Err(AuthError::NonLoopbackWithoutToken { addr })
    }
}

/// Server side: lets a request through when it carries the expected token (or when the server
/// has none), otherwise answers `UNAUTHENTICATED`.
#[derive(Clone, Debug, Default)]
pub struct TokenCheck {
    expected: Option<Arc<Vec<u8>>>,
}

impl TokenCheck {
    /// Checks for `token`; `None` lets every request through (loopback without a token).
    pub fn new(token: Option<&Token>) -> Self {
        TokenCheck {
            expected: token.map(|t| Arc::new(t.header_value().as_bytes().to_vec())),
        }
    }
}

impl Interceptor for TokenCheck {
    fn call(&mut self, request: Request<()>) -> Result<Request<()>, Status> {
        let Some(expected) = &self.expected else {
            return Ok(request);
        };
        let given = request
            .metadata()
            .get("authorization")
            .map(|v| v.as_bytes())
            .unwrap_or_default();
        if constant_time_eq(given, expected) {
            Ok(request)
        } else {
            let peer = request
                .remote_addr()
                .map_or_else(|| "unknown peer".to_string(), |a| a.to_string());
            tracing::warn!("rejected an RPC from {peer}: missing or wrong bearer token");
            Err(Status::unauthenticated("missing or wrong bearer token"))
        }
    }
}

/// Compares without an early exit, so response time does not reveal a token's prefix.
fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// Client side: attaches the token to every request (nothing when there is none). Use with a
/// generated client's `with_interceptor(channel, AttachToken::new(token))`.
#[derive(Clone, Debug, Default)]
pub struct AttachToken {
    header: Option<MetadataValue<Ascii>>,
}

impl AttachToken {
    pub fn new(token: Option<&Token>) -> Self {
        AttachToken {
            header: token.map(Token::header_value),
        }
    }
}

impl Interceptor for AttachToken {
    fn call(&mut self, mut request: Request<()>) -> Result<Request<()>, Status> {
        if let Some(header) = &self.header {
            request
                .metadata_mut()
                .insert("authorization", header.clone());
        }
        Ok(request)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request_with(header: Option<&str>) -> Request<()> {
        let mut r = Request::new(());
        if let Some(h) = header {
            r.metadata_mut()
                .insert("authorization", h.parse().expect("ascii"));
        }
        r
    }

    #[test]
    fn check_accepts_only_the_exact_token() {
        let token = Token::new("abc123").unwrap();
        let mut check = TokenCheck::new(Some(&token));
        assert!(check.call(request_with(Some("Bearer abc123"))).is_ok());
        for bad in [
            None,
            Some("Bearer abc124"),
            Some("Bearer abc1234"),
            Some("abc123"),
        ] {
            let status = check.call(request_with(bad)).unwrap_err();
            assert_eq!(status.code(), tonic::Code::Unauthenticated, "{bad:?}");
        }
    }

    #[test]
    fn attach_then_check_round_trips() {
        let token = Token::new("xyz").unwrap();
        let request = AttachToken::new(Some(&token))
            .call(Request::new(()))
            .unwrap();
        assert!(TokenCheck::new(Some(&token)).call(request).is_ok());
        assert!(TokenCheck::new(None).call(Request::new(())).is_ok());
    }

    #[test]
    fn token_file_is_trimmed_and_checked() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("token");
        std::fs::write(&path, "  s3cret \n").unwrap();
        assert_eq!(
            Token::from_file(&path).unwrap(),
            Token::new("s3cret").unwrap()
        );
        std::fs::write(&path, "\n").unwrap();
        let err = Token::from_file(&path).unwrap_err().to_string();
        assert!(err.contains("empty"), "{err}");
        let missing = Token::from_file(&dir.path().join("nope")).unwrap_err();
        assert!(matches!(missing, AuthError::Read { .. }));
    }
}
