//! The `roundtrip` section: one frame to a `plahx transport-peer` child and back, timed on the
//! parent's monotonic clock, for each transport and frame size.
//!
//! Transports: `shm` (iceoryx2 as the daemons configure it: a receiver polls for `--spin-us`,
//! then sleeps in the listener), `shm+tokio` (the same link, awaited in a tokio task as the
//! async daemons receive it), `shm-nospin` (receivers sleep at once, so every frame pays a
//! wake-up: the floor without polling), `grpc` (a tonic bidirectional stream on loopback,
//! current-thread runtimes on both ends) and `tcp` (a plain socket with length-prefixed
//! frames: the kernel's floor, the baseline of the ratio column).

use super::{ClusterArgs, Percentiles};
use crate::cli::peer::Peer;
use plahx_proto::bench::echo_client::EchoClient;
use plahx_proto::bench::Frame;
use plahx_proto::grpc::{self, GrpcOptions};
use plahx_proto::shm::{remove_prefix, LinkId, ShmConfig, ShmLink, ShmReceiver, ShmSender, Side};
use serde::Serialize;
use std::io::{Read, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How long one round trip may take before the section gives up.
const STUCK: Duration = Duration::from_secs(10);

/// The section's result.
#[derive(Serialize)]
pub struct RoundTrips {
    iterations: usize,
    warmup: usize,
    rows: Vec<Row>,
    /// CPU the echo peer used while waiting for a frame that did not come: what a latency
    /// gained by polling costs (a waiting receiver should cost nothing).
    idle: Vec<IdleCpu>,
    targets: Targets,
}

#[derive(Serialize)]
struct IdleCpu {
    transport: &'static str,
    /// CPU seconds per wall second of the waiting peer, in percent of one core.
    percent: f64,
}

#[derive(Serialize)]
struct Row {
    transport: &'static str,
    bytes: usize,
    /// Round-trip times in microseconds.
    micros: Percentiles,
    /// p50 divided by the raw TCP p50 at the same size.
    p50_vs_tcp: Option<f64>,
}

#[derive(Serialize)]
struct Targets {
    shm_p50_us: f64,
    grpc_p50_us: f64,
}

pub fn measure(args: &ClusterArgs) -> Result<RoundTrips, String> {
    let mut rows = Vec::new();
    let mut idle = Vec::new();
    let (shm, waiting) = measure_shm(args, ShmRows::Daemons)?;
    rows.extend(shm);
    idle.push(waiting);
    if args.spin_us > 0 {
        let (sleeping, waiting) = measure_shm(args, ShmRows::NoSpin)?;
        rows.extend(sleeping);
        idle.push(waiting);
    }
    rows.extend(measure_grpc(args)?);
    rows.extend(measure_tcp(args)?);
    for i in 0..rows.len() {
        let tcp = rows
            .iter()
            .find(|r| r.transport == "tcp" && r.bytes == rows[i].bytes)
            .map(|r| r.micros.p50);
        rows[i].p50_vs_tcp = tcp.map(|t| rows[i].micros.p50 / t);
    }
    Ok(RoundTrips {
        iterations: args.iterations,
        warmup: args.warmup,
        rows,
        idle,
        targets: Targets {
            shm_p50_us: 10.0,
            grpc_p50_us: 200.0,
        },
    })
}

/// Runs `warmup + iterations` round trips of `round_trip`, keeping the last `iterations`.
fn time_loop(
    args: &ClusterArgs,
    mut round_trip: impl FnMut() -> Result<(), String>,
) -> Result<Percentiles, String> {
    let mut micros = Vec::with_capacity(args.iterations);
    for i in 0..args.warmup + args.iterations.max(1) {
        let start = Instant::now();
        round_trip()?;
        if i >= args.warmup {
            micros.push(start.elapsed().as_secs_f64() * 1e6);
        }
    }
    Ok(Percentiles::of(micros))
}

fn row(transport: &'static str, bytes: usize, micros: Percentiles) -> Row {
    Row {
        transport,
        bytes,
        micros,
        p50_vs_tcp: None,
    }
}

/// CPU seconds `pid` has used so far (user + system, from /proc).
fn cpu_seconds_of(pid: i32) -> Result<f64, String> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map_err(|e| format!("/proc/{pid}/stat: {e}"))?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let field = |i: usize| -> Result<f64, String> {
        rest.split_whitespace()
            .nth(i - 3)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| format!("/proc/{pid}/stat: no field {i}"))
    };
    // SAFETY: sysconf only reads a constant of the system.
    let ticks = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as f64;
    Ok((field(14)? + field(15)?) / ticks)
}

/// The peer's CPU over one second in which no frame comes.
fn idle_cpu(transport: &'static str, pid: i32) -> Result<IdleCpu, String> {
    let (cpu, wall) = (cpu_seconds_of(pid)?, Instant::now());
    std::thread::sleep(Duration::from_secs(1));
    let used = cpu_seconds_of(pid)? - cpu;
    Ok(IdleCpu {
        transport,
        percent: 100.0 * used / wall.elapsed().as_secs_f64(),
    })
}

/// Which shared-memory rows one peer is measured for.
#[derive(Clone, Copy, PartialEq)]
enum ShmRows {
    /// `shm` and `shm+tokio`: the daemons' receivers.
    Daemons,
    /// `shm-nospin`: the link alone, receivers that sleep at once.
    NoSpin,
}

impl ShmRows {
    fn name(self) -> &'static str {
        match self {
            ShmRows::Daemons => "shm",
            ShmRows::NoSpin => "shm-nospin",
        }
    }

    /// How long both ends poll before they sleep.
    fn spin(self, args: &ClusterArgs) -> Duration {
        match self {
            ShmRows::Daemons => Duration::from_micros(args.spin_us),
            ShmRows::NoSpin => Duration::ZERO,
        }
    }
}

/// The `rows`, and the peer's CPU while it waits.
fn measure_shm(args: &ClusterArgs, rows_of: ShmRows) -> Result<(Vec<Row>, IdleCpu), String> {
    let spin = rows_of.spin(args);
    let mut config = ShmConfig::unique("bench");
    config.spin_before_wait = spin;
    let spin_us = spin.as_micros().to_string();
    let id = LinkId::new("bench", "echo").map_err(|e| e.to_string())?;
    let link = ShmLink::open(&config, &id, Side::Coordinator).map_err(|e| e.to_string())?;
    let mut peer = Peer::spawn(&[
        "shm-echo",
        "--prefix",
        config.prefix(),
        "--cluster",
        "bench",
        "--worker",
        "echo",
        "--spin-us",
        &spin_us,
    ])
    .map_err(|e| format!("spawn the shm peer: {e}"))?;
    link.wait_for_peer(STUCK).map_err(|e| e.to_string())?;
    let (mut sender, mut receiver) = link.split();
    let mut rows = Vec::new();
    for &size in &args.sizes {
        let frame = vec![0xA5u8; size];
        let micros = time_loop(args, || shm_round_trip(&mut sender, &mut receiver, &frame))?;
        rows.push(row(rows_of.name(), size, micros));
    }
    let runtime = current_thread_runtime()?;
    let mut frames = {
        let _inside = runtime.enter();
        receiver.into_async().map_err(|e| e.to_string())?
    };
    let sizes: &[usize] = if rows_of == ShmRows::Daemons {
        &args.sizes
    } else {
        &[]
    };
    for &size in sizes {
        let frame = vec![0xA5u8; size];
        let micros = time_loop(args, || {
            sender.send(&frame).map_err(|e| e.to_string())?;
            // Read in place, as the daemons decode their frames.
            let echoed = runtime.block_on(async {
                tokio::time::timeout(STUCK, frames.recv_with(<[u8]>::len)).await
            });
            match echoed {
                Ok(Some(Ok(len))) if len == frame.len() => Ok(()),
                Ok(Some(Ok(len))) => Err(format!("echo of {len} bytes, sent {size}")),
                Ok(Some(Err(e))) => Err(e.to_string()),
                Ok(None) => Err("the shm link failed".into()),
                Err(_) => Err(format!("no echo within {STUCK:?}")),
            }
        })?;
        rows.push(row("shm+tokio", size, micros));
    }
    let idle = idle_cpu(rows_of.name(), peer.pid())?;
    sender.send(&[]).map_err(|e| e.to_string())?; // asks the peer to stop
    if !peer.wait_timeout(STUCK).is_some_and(|s| s.success()) {
        return Err("the shm peer did not stop cleanly".into());
    }
    drop((sender, frames, peer));
    remove_prefix(&config).map_err(|e| e.to_string())?;
    Ok((rows, idle))
}

fn shm_round_trip(
    sender: &mut ShmSender,
    receiver: &mut ShmReceiver,
    frame: &[u8],
) -> Result<(), String> {
    sender.send(frame).map_err(|e| e.to_string())?;
    match receiver.recv_with_timeout(STUCK, |echo| echo.len()) {
        Ok(Some(len)) if len == frame.len() => Ok(()),
        Ok(Some(len)) => Err(format!("echo of {len} bytes, sent {}", frame.len())),
        Ok(None) => Err(format!("no echo within {STUCK:?}")),
        Err(e) => Err(e.to_string()),
    }
}

fn current_thread_runtime() -> Result<tokio::runtime::Runtime, String> {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| e.to_string())
}

/// A ready-file path no other run uses, removed on drop.
struct ReadyFile(PathBuf);

impl ReadyFile {
    fn new(what: &str) -> ReadyFile {
        static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        ReadyFile(std::env::temp_dir().join(format!(
            "plahx-bench-{what}-{}-{n}.addr",
            std::process::id()
        )))
    }

    fn arg(&self) -> &str {
        self.0.to_str().expect("temp paths are UTF-8 here")
    }

    fn wait(&self) -> Result<std::net::SocketAddr, String> {
        grpc::read_ready_file(&self.0, STUCK).map_err(|e| e.to_string())
    }
}

impl Drop for ReadyFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn measure_grpc(args: &ClusterArgs) -> Result<Vec<Row>, String> {
    let ready = ReadyFile::new("grpc");
    let _peer = Peer::spawn(&["grpc-echo", "--ready-file", ready.arg()])
        .map_err(|e| format!("spawn the gRPC peer: {e}"))?;
    let addr = ready.wait()?;
    let runtime = current_thread_runtime()?;
    let options = GrpcOptions::default();
    let (requests, mut responses) = runtime.block_on(async {
        let channel = grpc::connect(&format!("http://{addr}"), &options)
            .await
            .map_err(|e| format!("connect to {addr}: {e}"))?;
        let mut client = EchoClient::new(channel)
            .max_decoding_message_size(options.max_message_bytes)
            .max_encoding_message_size(options.max_message_bytes);
        let (tx, rx) = tokio::sync::mpsc::channel::<Frame>(1);
        let responses = client
            .echo(tokio_stream::wrappers::ReceiverStream::new(rx))
            .await
            .map_err(|e| format!("open the echo stream: {e}"))?
            .into_inner();
        Ok::<_, String>((tx, responses))
    })?;
    let mut rows = Vec::new();
    for &size in &args.sizes {
        let data = vec![0xA5u8; size];
        let micros = time_loop(args, || {
            runtime.block_on(async {
                requests
                    .send(Frame { data: data.clone() })
                    .await
                    .map_err(|_| "the echo stream closed".to_string())?;
                match tokio::time::timeout(STUCK, responses.message()).await {
                    Ok(Ok(Some(echo))) if echo.data.len() == size => Ok(()),
                    Ok(Ok(Some(echo))) => {
                        Err(format!("echo of {} bytes, sent {size}", echo.data.len()))
                    }
                    Ok(Ok(None)) => Err("the echo stream ended".to_string()),
                    Ok(Err(status)) => Err(format!("echo failed: {status}")),
                    Err(_) => Err(format!("no echo within {STUCK:?}")),
                }
            })
        })?;
        rows.push(row("grpc", size, micros));
    }
    Ok(rows)
}

fn measure_tcp(args: &ClusterArgs) -> Result<Vec<Row>, String> {
    let ready = ReadyFile::new("tcp");
    let _peer = Peer::spawn(&["tcp-echo", "--ready-file", ready.arg()])
        .map_err(|e| format!("spawn the TCP peer: {e}"))?;
    let addr = ready.wait()?;
    let mut stream = std::net::TcpStream::connect(addr).map_err(|e| e.to_string())?;
    stream.set_nodelay(true).map_err(|e| e.to_string())?;
    stream
        .set_read_timeout(Some(STUCK))
        .map_err(|e| e.to_string())?;
    let mut rows = Vec::new();
    for &size in &args.sizes {
        let mut message = (size as u32).to_le_bytes().to_vec();
        message.extend(std::iter::repeat_n(0xA5u8, size));
        let mut echo = vec![0u8; message.len()];
        let micros = time_loop(args, || {
            stream.write_all(&message).map_err(|e| e.to_string())?;
            stream.read_exact(&mut echo).map_err(|e| e.to_string())
        })?;
        rows.push(row("tcp", size, micros));
    }
    Ok(rows)
}

impl RoundTrips {
    pub fn print(&self) {
        println!(
            "Signal round trip between two processes on this host ({} round trips after {} warm-up)",
            self.iterations, self.warmup
        );
        println!(
            "{:<11} {:>8} {:>10} {:>10} {:>10} {:>10} {:>11}",
            "transport", "bytes", "p50 µs", "p99 µs", "mean µs", "max µs", "p50 vs tcp"
        );
        for r in &self.rows {
            let ratio = r.p50_vs_tcp.map_or("-".to_string(), |x| format!("{x:.2}×"));
            println!(
                "{:<11} {:>8} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>11}",
                r.transport,
                r.bytes,
                r.micros.p50,
                r.micros.p99,
                r.micros.mean,
                r.micros.max,
                ratio
            );
        }
        let idle: Vec<String> = self
            .idle
            .iter()
            .map(|i| format!("{} {:.1} %", i.transport, i.percent))
            .collect();
        println!(
            "waiting peer's CPU with no frames for 1 s (% of a core): {}",
            idle.join(", ")
        );
        println!(
            "targets: shm p50 ≤ {} µs, gRPC p50 ≤ {} µs\n",
            self.targets.shm_p50_us, self.targets.grpc_p50_us
        );
    }
}

/// A one-way message cost `latency + bytes · per_byte`, fitted to half the gRPC p50 round
/// trips at the smallest and the largest size measured (the simulated cluster spans hosts,
/// so its messages travel over gRPC).
#[derive(Serialize, Clone, Copy, Debug)]
pub struct OneWay {
    pub latency_seconds: f64,
    pub seconds_per_byte: f64,
}

impl RoundTrips {
    pub fn one_way_model(&self) -> Option<OneWay> {
        let grpc: Vec<&Row> = self.rows.iter().filter(|r| r.transport == "grpc").collect();
        let small = grpc.iter().min_by_key(|r| r.bytes)?;
        let large = grpc.iter().max_by_key(|r| r.bytes)?;
        let half = |r: &Row| r.micros.p50 * 1e-6 / 2.0;
        let per_byte = if large.bytes > small.bytes {
            ((half(large) - half(small)) / (large.bytes - small.bytes) as f64).max(0.0)
        } else {
            0.0
        };
        Some(OneWay {
            latency_seconds: (half(small) - per_byte * small.bytes as f64).max(0.0),
            seconds_per_byte: per_byte,
        })
    }
}
