//! `plahx watch URL`: a coordinator's events as they happen (generations, f_global, plans,
//! workers joining and lost), one line each, or JSON lines.

use super::Exit;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct WatchArgs {
    /// The coordinator's URL (http://HOST:PORT, over its gRPC Jobs service), or its zenoh
    /// router (zenoh/HOST:PORT, the coordinator's --zenoh address).
    #[arg(value_name = "URL|zenoh/ADDR")]
    target: String,
    /// The cluster name (zenoh keys; the coordinator's --cluster).
    #[arg(long, default_value = "plahx", value_name = "NAME")]
    cluster: String,
    /// Only this job's events.
    #[arg(long, value_name = "ID")]
    job: Option<String>,
    /// File whose first line is the cluster's token.
    #[arg(long, value_name = "FILE")]
    token_file: Option<PathBuf>,
    /// One JSON object per event.
    #[arg(long)]
    json: bool,
}

pub fn run(a: WatchArgs) -> Exit {
    if let Some(addr) = a.target.strip_prefix("zenoh/") {
        return watch_zenoh(addr, &a);
    }
    let token = match super::daemon::token(&a.token_file) {
        Ok(t) => t,
        Err(e) => return e,
    };
    let result = super::daemon::runtime().block_on(async {
        let mut client = super::client::jobs_client(&a.target, token).await?;
        let mut stream = client
            .watch(plahx_proto::v1::WatchRequest {
                job_id: a.job.clone().unwrap_or_default(),
            })
            .await
            .map_err(|s| s.message().to_string())?
            .into_inner();
        loop {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => return Ok(()),
                m = stream.message() => match m {
                    Ok(Some(e)) => {
                        if a.json {
                            println!("{}", plahx_coordinator::events::to_json(&e));
                        } else {
                            println!("{}", plahx_coordinator::events::to_line(&e));
                        }
                    }
                    Ok(None) => return Ok(()),
                    Err(s) => return Err(s.message().to_string()),
                }
            }
        }
    });
    match result {
        Ok(()) => Exit::Success,
        Err(e) => {
            eprintln!("error: watch: {e}");
            Exit::Failure
        }
    }
}

/// Follows the run events the coordinator publishes on zenoh (best effort: what is
/// published while this watcher is connected).
fn watch_zenoh(addr: &str, a: &WatchArgs) -> Exit {
    let addr: std::net::SocketAddr = match addr.parse() {
        Ok(addr) => addr,
        Err(e) => {
            eprintln!("error: zenoh address `{addr}`: {e} (expected zenoh/HOST:PORT)");
            return Exit::InputError;
        }
    };
    let result = super::daemon::runtime().block_on(async {
        use plahx_proto::bus::{Bus, BusConfig};
        let bus = Bus::open(&BusConfig::member(addr), &a.cluster)
            .await
            .map_err(|e| e.to_string())?;
        let mut events = bus
            .event_subscriber::<serde_json::Value>(a.job.as_deref())
            .await
            .map_err(|e| e.to_string())?;
        eprintln!(
            "watching {} on zenoh tcp/{addr} (cluster {})",
            a.job
                .as_deref()
                .map_or("every run".to_string(), |j| format!("job {j}")),
            a.cluster
        );
        loop {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => return Ok(()),
                e = events.next() => match e {
                    Some(Ok(e)) if a.json => println!("{}", e.event),
                    Some(Ok(e)) => println!("{}", e.event["text"].as_str().unwrap_or("?")),
                    Some(Err(e)) => eprintln!("warning: {e}"),
                    None => return Ok::<(), String>(()),
                }
            }
        }
    });
    match result {
        Ok(()) => Exit::Success,
        Err(e) => {
            eprintln!("error: watch {}: {e}", a.target);
            Exit::Failure
        }
    }
}

#[derive(Args, Debug)]
pub struct StatusArgs {
    /// The coordinator's URL (http://HOST:PORT).
    #[arg(value_name = "URL")]
    target: String,
    /// File whose first line is the cluster's token.
    #[arg(long, value_name = "FILE")]
    token_file: Option<PathBuf>,
    /// One JSON object.
    #[arg(long)]
    json: bool,
}

/// `plahx status URL`: the coordinator's workers and job counts.
pub fn status(a: StatusArgs) -> Exit {
    let token = match super::daemon::token(&a.token_file) {
        Ok(t) => t,
        Err(e) => return e,
    };
    let reply = super::daemon::runtime().block_on(async {
        let mut client = super::client::jobs_client(&a.target, token).await?;
        client
            .status(plahx_proto::v1::StatusRequest {})
            .await
            .map(|r| r.into_inner())
            .map_err(|s| s.message().to_string())
    });
    let r = match reply {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: status: {e}");
            return Exit::Failure;
        }
    };
    if a.json {
        let workers: Vec<serde_json::Value> = r
            .workers
            .iter()
            .map(|w| serde_json::json!({"id": w.id, "name": w.name, "transport": w.transport, "threads": w.threads}))
            .collect();
        println!(
            "{}",
            serde_json::json!({"protocol_version": r.protocol_version, "workers": workers, "jobs_running": r.jobs_running, "jobs_queued": r.jobs_queued, "jobs_finished": r.jobs_finished})
        );
    } else {
        println!(
            "{} workers; jobs: {} running, {} queued, {} finished",
            r.workers.len(),
            r.jobs_running,
            r.jobs_queued,
            r.jobs_finished
        );
        for w in &r.workers {
            println!(
                "  {} {:<12} {:<5} {} threads",
                w.id, w.name, w.transport, w.threads
            );
        }
    }
    Exit::Success
}
