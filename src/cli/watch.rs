//! `plahx watch URL`: a coordinator's events as they happen (generations, f_global, plans,
//! workers joining and lost), one line each, or JSON lines.

use super::Exit;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct WatchArgs {
    /// The coordinator's URL (http://HOST:PORT).
    #[arg(value_name = "URL")]
    target: String,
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
    let token = match &a.token_file {
        Some(f) => match plahx_coordinator::read_token(f) {
            Ok(t) => Some(t),
            Err(e) => {
                eprintln!("error: {e}");
                return Exit::InputError;
            }
        },
        None => None,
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
                            println!("{}", event_json(&e));
                        } else {
                            println!("{}", super::client::event_line(&e));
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

fn event_json(e: &plahx_proto::v1::JobEvent) -> serde_json::Value {
    use plahx_proto::v1::job_event::Kind;
    let (kind, body) = match &e.kind {
        Some(Kind::Accepted(a)) => (
            "accepted",
            serde_json::json!({"ground_actions": a.ground_actions, "ground_facts": a.ground_facts, "workers": a.workers}),
        ),
        Some(Kind::Generation(g)) => (
            "generation",
            serde_json::json!({"generation": g.generation, "f_global": g.f_global, "archive": g.archive}),
        ),
        Some(Kind::Plan(p)) => (
            "plan",
            serde_json::json!({"cost": p.cost, "island": p.island, "generation": p.generation}),
        ),
        Some(Kind::Worker(w)) => (
            "worker",
            serde_json::json!({"worker": w.worker, "change": w.change, "detail": w.detail}),
        ),
        Some(Kind::Result(r)) => ("result", serde_json::json!({"error": r.error})),
        None => ("unknown", serde_json::json!({})),
    };
    serde_json::json!({"job": e.job_id, "seconds": e.seconds, "kind": kind, "event": body})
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
    let token = match &a.token_file {
        Some(f) => match plahx_coordinator::read_token(f) {
            Ok(t) => Some(t),
            Err(e) => {
                eprintln!("error: {e}");
                return Exit::InputError;
            }
        },
        None => None,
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
