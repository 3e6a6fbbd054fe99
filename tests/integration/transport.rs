//! The cluster's transports between real processes: the test is one end, a
//! `plahx transport-peer` child the other. Each test has its own iceoryx2 prefix, zenoh
//! cluster name and ports, so they run in parallel.

use crate::common::plahx;
use plahx_proto::bench::echo_client::EchoClient;
use plahx_proto::bench::Frame;
use plahx_proto::bus::{Bus, BusConfig, MembershipEvent, MembershipWatch};
use plahx_proto::grpc::{self, AttachToken, GrpcOptions, Token};
use plahx_proto::shm::{
    cleanup_stale, leftover_files, remove_prefix, LinkId, ShmConfig, ShmLink, Side,
};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

/// Generous bound on any single wait, so a broken transport fails instead of hanging.
const PATIENCE: Duration = Duration::from_secs(20);

/// A `plahx transport-peer` child, killed and reaped when dropped.
struct PeerChild(Child);

impl PeerChild {
    fn spawn(args: &[&str]) -> PeerChild {
        let child = plahx()
            .arg("transport-peer")
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .spawn()
            .expect("plahx transport-peer starts");
        PeerChild(child)
    }

    fn kill9(&mut self) {
        // SAFETY: kill(2) on our own, not yet reaped child.
        unsafe { libc::kill(self.0.id() as i32, libc::SIGKILL) };
        self.0.wait().expect("reap the killed child");
    }

    fn wait_exit(&mut self) -> std::process::ExitStatus {
        let deadline = Instant::now() + PATIENCE;
        loop {
            if let Some(status) = self.0.try_wait().expect("try_wait") {
                return status;
            }
            assert!(Instant::now() < deadline, "the peer did not exit");
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for PeerChild {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn shm_peer(config: &ShmConfig, worker: &str) -> PeerChild {
    PeerChild::spawn(&[
        "shm-echo",
        "--prefix",
        config.prefix(),
        "--cluster",
        "it",
        "--worker",
        worker,
    ])
}

/// Bytes that differ per size and position, so a misplaced or stale frame is noticed.
fn pattern(len: usize) -> Vec<u8> {
    (0..len).map(|i| (i.wrapping_mul(31) ^ len) as u8).collect()
}

#[test]
fn shm_frames_cross_two_processes_and_shutdown_leaves_no_file() {
    let config = ShmConfig::unique("itexchange");
    let id = LinkId::new("it", "echo").unwrap();
    let mut link = ShmLink::open(&config, &id, Side::Coordinator).unwrap();
    let mut peer = shm_peer(&config, "echo");
    link.wait_for_peer(PATIENCE).unwrap();
    // Past the initial 64 KiB segment: the segments grow on both sides.
    for len in [1, 1000, 100_000, 1_000_000, 7] {
        let frame = pattern(len);
        link.send(&frame).unwrap();
        let echo = link.recv_timeout(PATIENCE).unwrap().expect("an echo");
        assert_eq!(echo.len(), len);
        assert!(echo == frame, "echo of {len} bytes differs");
    }
    assert!(
        !leftover_files(config.prefix()).unwrap().is_empty(),
        "an open link has files under its prefix"
    );
    link.send(&[]).unwrap(); // the peer's stop frame
    assert!(peer.wait_exit().success());
    drop(link);
    remove_prefix(&config).unwrap();
    assert_eq!(
        leftover_files(config.prefix()).unwrap(),
        Vec::<std::path::PathBuf>::new()
    );
}

#[test]
fn a_sigkilled_peers_shm_resources_are_cleaned_up() {
    let config = ShmConfig::unique("itstale");
    let id = LinkId::new("it", "doomed").unwrap();
    let mut link = ShmLink::open(&config, &id, Side::Coordinator).unwrap();
    let mut peer = shm_peer(&config, "doomed");
    link.wait_for_peer(PATIENCE).unwrap();
    // One echo first: the peer has opened all four services (a process killed half-way
    // through creating a service leaves state iceoryx2 cannot clean, a different case).
    link.send(b"ready?").unwrap();
    assert!(
        link.recv_timeout(PATIENCE).unwrap().is_some(),
        "the peer echoes"
    );
    peer.kill9();
    // The killed worker's node, ports and segments are still there until someone cleans up.
    let before = leftover_files(config.prefix()).unwrap().len();
    let report = cleanup_stale(&config).unwrap();
    assert_eq!(report.alive_nodes, 1, "our own node: {report:?}");
    assert!(report.removed_dead_nodes >= 1, "{report:?}");
    let after = leftover_files(config.prefix()).unwrap().len();
    assert!(
        after < before,
        "cleanup removed files ({before} before, {after} after)"
    );
    assert_eq!(cleanup_stale(&config).unwrap().removed_dead_nodes, 0);
    drop(link);
    remove_prefix(&config).unwrap();
    assert!(leftover_files(config.prefix()).unwrap().is_empty());
}

fn multi_thread_runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .unwrap()
}

async fn next_event(watch: &mut MembershipWatch) -> MembershipEvent {
    tokio::time::timeout(PATIENCE, watch.next())
        .await
        .expect("a membership event in time")
        .expect("the watch is open")
}

#[test]
fn zenoh_reports_a_sigkilled_token_holder_as_left() {
    multi_thread_runtime().block_on(async {
        let cluster = format!("it{}", std::process::id());
        let bus = Bus::open(
            &BusConfig::coordinator("127.0.0.1:0".parse().unwrap()),
            &cluster,
        )
        .await
        .unwrap();
        let router = bus.listen_addr().unwrap().to_string();
        let mut watch = bus.watch_members().await.unwrap();
        let mut holder = PeerChild::spawn(&[
            "hold-token",
            "--connect",
            &router,
            "--cluster",
            &cluster,
            "--name",
            "w1",
        ]);
        assert_eq!(
            next_event(&mut watch).await,
            MembershipEvent::Joined("w1".into())
        );
        holder.kill9();
        assert_eq!(
            next_event(&mut watch).await,
            MembershipEvent::Left("w1".into())
        );
        bus.close().await.unwrap();
    });
}

#[test]
fn grpc_with_a_token_answers_a_wrong_one_with_unauthenticated() {
    let dir = tempfile::tempdir().unwrap();
    let token_file = dir.path().join("token");
    std::fs::write(&token_file, "the-right-token\n").unwrap();
    let ready = dir.path().join("ready");
    let _server = PeerChild::spawn(&[
        "grpc-echo",
        "--listen",
        "127.0.0.1:0",
        "--ready-file",
        ready.to_str().unwrap(),
        "--token-file",
        token_file.to_str().unwrap(),
    ]);
    let addr = grpc::read_ready_file(&ready, PATIENCE).unwrap();
    assert!(addr.ip().is_loopback() && addr.port() != 0);
    multi_thread_runtime().block_on(async {
        let channel = grpc::connect(&format!("http://{addr}"), &GrpcOptions::default())
            .await
            .unwrap();
        let echo = |token: Option<&str>| {
            let token = token.map(|t| Token::new(t).unwrap());
            let mut client =
                EchoClient::with_interceptor(channel.clone(), AttachToken::new(token.as_ref()));
            async move {
                let frames = tokio_stream::iter(vec![Frame {
                    data: b"ping".to_vec(),
                }]);
                let mut replies = client.echo(frames).await?.into_inner();
                Ok::<_, tonic::Status>(replies.message().await?.map(|f| f.data))
            }
        };
        for wrong in [Some("the-wrong-token"), None] {
            let status = echo(wrong).await.unwrap_err();
            assert_eq!(
                status.code(),
                tonic::Code::Unauthenticated,
                "{wrong:?}: {status}"
            );
        }
        assert_eq!(
            echo(Some("the-right-token")).await.unwrap(),
            Some(b"ping".to_vec())
        );
    });
}

#[test]
fn listening_beyond_loopback_without_a_token_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let ready = dir.path().join("ready");
    let out = plahx()
        .args([
            "transport-peer",
            "grpc-echo",
            "--listen",
            "0.0.0.0:0",
            "--ready-file",
        ])
        .arg(&ready)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("refusing to listen on 0.0.0.0:0 without --token-file"),
        "{stderr}"
    );
    assert!(!ready.exists(), "nothing was bound, so no ready file");
}
