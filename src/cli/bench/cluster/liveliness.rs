//! The `liveliness` section: a coordinator-side zenoh router watches worker tokens; a
//! `plahx transport-peer hold-token` child declares one, and is then killed (SIGKILL) or
//! stopped (SIGSTOP). The time from the signal to the watch's `Left` is what the cluster's
//! failure detector costs on one host.
//!
//! SIGKILL: the kernel closes the child's socket, the router drops the session and its token
//! at once. SIGSTOP: the socket stays open, so only the child's lease (`--lease-ms`) running
//! out without keep-alives ends the session.

use super::{ClusterArgs, Percentiles};
use crate::cli::peer::Peer;
use plahx_proto::bus::{Bus, BusConfig, MembershipEvent, MembershipWatch};
use serde::Serialize;
use std::time::{Duration, Instant};

/// The section's result.
#[derive(Serialize)]
pub struct Detection {
    /// Lease announced by the token holder.
    holder_lease_ms: u64,
    /// Lease announced by the coordinator's router.
    coordinator_lease_ms: u64,
    rows: Vec<DetectionRow>,
}

#[derive(Serialize)]
struct DetectionRow {
    signal: &'static str,
    /// Milliseconds from the signal to `Left`.
    millis: Percentiles,
}

pub fn measure(args: &ClusterArgs) -> Result<Detection, String> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| e.to_string())?;
    runtime.block_on(measure_async(args))
}

async fn measure_async(args: &ClusterArgs) -> Result<Detection, String> {
    let config = BusConfig::coordinator("127.0.0.1:0".parse().expect("address"));
    let cluster = format!("bench{}", std::process::id());
    let bus = Bus::open(&config, &cluster)
        .await
        .map_err(|e| e.to_string())?;
    let addr = bus.listen_addr().expect("a router listens");
    let mut watch = bus.watch_members().await.map_err(|e| e.to_string())?;
    let lease = Duration::from_millis(args.lease_ms);
    let mut rows = Vec::new();
    for (signal, name) in [(libc::SIGKILL, "SIGKILL"), (libc::SIGSTOP, "SIGSTOP")] {
        let mut millis = Vec::new();
        for trial in 0..args.trials.max(1) {
            let worker = format!("{}-{trial}", name.to_lowercase());
            let elapsed = detect(&mut watch, addr, &cluster, &worker, signal, lease).await?;
            millis.push(elapsed.as_secs_f64() * 1e3);
        }
        rows.push(DetectionRow {
            signal: name,
            millis: Percentiles::of(millis),
        });
    }
    bus.close().await.map_err(|e| e.to_string())?;
    Ok(Detection {
        holder_lease_ms: args.lease_ms,
        coordinator_lease_ms: config.lease().as_millis() as u64,
        rows,
    })
}

/// One trial: start a token holder, wait until it joined, signal it, time the `Left`.
async fn detect(
    watch: &mut MembershipWatch,
    router: std::net::SocketAddr,
    cluster: &str,
    worker: &str,
    signal: i32,
    lease: Duration,
) -> Result<Duration, String> {
    let peer = Peer::spawn(&[
        "hold-token",
        "--connect",
        &router.to_string(),
        "--cluster",
        cluster,
        "--name",
        worker,
        "--lease-ms",
        &lease.as_millis().to_string(),
    ])
    .map_err(|e| format!("spawn the token holder: {e}"))?;
    let joined = MembershipEvent::Joined(worker.to_string());
    wait_for(watch, &joined, Duration::from_secs(10)).await?;
    // Let the session settle past its first keep-alive before the fault.
    tokio::time::sleep(Duration::from_millis(200)).await;
    let start = Instant::now();
    peer.signal(signal);
    let left = MembershipEvent::Left(worker.to_string());
    wait_for(watch, &left, lease * 5 + Duration::from_secs(5)).await?;
    let elapsed = start.elapsed();
    drop(peer); // kills a stopped holder and reaps it
    Ok(elapsed)
}

async fn wait_for(
    watch: &mut MembershipWatch,
    wanted: &MembershipEvent,
    timeout: Duration,
) -> Result<(), String> {
    let deadline = tokio::time::Instant::now() + timeout;
    loop {
        match tokio::time::timeout_at(deadline, watch.next()).await {
            Ok(Some(event)) if &event == wanted => return Ok(()),
            Ok(Some(_)) => {}
            Ok(None) => return Err("the membership watch closed".into()),
            Err(_) => return Err(format!("no {wanted:?} within {timeout:?}")),
        }
    }
}

impl Detection {
    pub fn print(&self) {
        println!(
            "Liveliness loss detection (zenoh, one host; holder lease {} ms, coordinator lease {} ms)",
            self.holder_lease_ms, self.coordinator_lease_ms
        );
        println!(
            "{:<8} {:>7} {:>11} {:>11} {:>11}",
            "signal", "trials", "median ms", "mean ms", "max ms"
        );
        for r in &self.rows {
            println!(
                "{:<8} {:>7} {:>11.1} {:>11.1} {:>11.1}",
                r.signal, r.millis.n, r.millis.p50, r.millis.mean, r.millis.max
            );
        }
        println!("target: a SIGKILLed worker noticed within 1000 ms\n");
    }
}
