//! The client side of the cluster: submit a job (`plahx plan --cluster`) or a task in words
//! (`plahx solve --cluster`) to a coordinator and follow it to its result.

use super::daemon::runtime;
use super::Exit;
use plahx_core::planner::PlanReport;
use plahx_proto::grpc::{AttachToken, Token};
use plahx_proto::v1::{self, job_event::Kind, jobs_client::JobsClient};
use plahx_worker::connect;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// A job's result as the coordinator returned it.
pub struct ClusterResult {
    pub report: PlanReport,
    /// The whole JSON (the report plus its `cluster` object).
    pub json: serde_json::Value,
}

/// Why a cluster job gave no report.
pub enum ClusterError {
    /// The coordinator rejected the job's input (the message names the file and position).
    Input(String),
    /// Unreachable coordinator, no workers, a failed stream.
    Resource(String),
    /// Stopped by Ctrl-C before it had a report.
    Cancelled(String),
    Internal(String),
}

impl ClusterError {
    /// Prints the error and gives the exit code of its class.
    pub fn report(self) -> Exit {
        let (line, exit) = match self {
            // A rendered diagnostic (file, line, column) says `error:` itself.
            ClusterError::Input(e) if e.starts_with("error") => (e, Exit::InputError),
            ClusterError::Input(e) => (format!("error: {e}"), Exit::InputError),
            ClusterError::Resource(e) => (format!("error: cluster: {e}"), Exit::Failure),
            ClusterError::Cancelled(e) => (e, Exit::Interrupted),
            ClusterError::Internal(e) => (format!("internal error: {e}"), Exit::Failure),
        };
        eprintln!("{line}");
        exit
    }
}

fn classify(class: &str, message: String) -> ClusterError {
    match class {
        "input" => ClusterError::Input(message),
        "resource" => ClusterError::Resource(message),
        "cancelled" => ClusterError::Cancelled(message),
        _ => ClusterError::Internal(message),
    }
}

/// The error of a refused call (before any event): its class, and the status code in words.
fn call_error(s: tonic::Status) -> ClusterError {
    classify(plahx_proto::grpc::error_class(s.code()), status_message(&s))
}

type Client = JobsClient<
    tonic::service::interceptor::InterceptedService<tonic::transport::Channel, AttachToken>,
>;

/// A Jobs client for `url` with the token.
pub async fn jobs_client(url: &str, token: Option<Token>) -> Result<Client, String> {
    let channel = connect(url).await.map_err(|e| e.to_string())?;
    Ok(
        JobsClient::with_interceptor(channel, AttachToken::new(token.as_ref()))
            .max_decoding_message_size(256 << 20)
            .max_encoding_message_size(256 << 20),
    )
}

fn status_message(s: &tonic::Status) -> String {
    match s.code() {
        tonic::Code::Unauthenticated => {
            format!("the coordinator refused the token: {}", s.message())
        }
        _ => format!("{:?}: {}", s.code(), s.message()),
    }
}

/// Submits `spec` and waits for the result; the first Ctrl-C (`cancel`) cancels the job on
/// the coordinator and still waits for its (cancelled) report.
pub fn submit(
    url: &str,
    token: Option<Token>,
    spec: v1::JobSpec,
    cancel: Arc<AtomicBool>,
) -> Result<ClusterResult, ClusterError> {
    submit_as(url, token, spec, String::new(), cancel)
}

/// [`submit`] under a caller's job id (sweeps): a job the coordinator's journal has finished
/// returns its journaled result instead of running again.
pub fn submit_as(
    url: &str,
    token: Option<Token>,
    spec: v1::JobSpec,
    job_id: String,
    cancel: Arc<AtomicBool>,
) -> Result<ClusterResult, ClusterError> {
    let json = runtime().block_on(async move {
        let mut client = jobs_client(url, token)
            .await
            .map_err(ClusterError::Resource)?;
        let stream = client
            .submit(v1::SubmitRequest {
                spec: Some(spec),
                job_id,
                detach: false,
            })
            .await
            .map_err(call_error)?
            .into_inner();
        follow(&mut client, stream, &cancel).await
    })?;
    let report: PlanReport = serde_json::from_value(json.clone())
        .map_err(|e| ClusterError::Internal(format!("unreadable report: {e}")))?;
    Ok(ClusterResult { report, json })
}

/// Hands a task in words to the coordinator (`plahx solve --cluster`), which translates and
/// plans it; the result is the JSON `plahx solve --json` prints. Ctrl-C as in [`submit`].
pub fn solve(
    url: &str,
    token: Option<Token>,
    spec: v1::SolveSpec,
    cancel: Arc<AtomicBool>,
) -> Result<serde_json::Value, ClusterError> {
    runtime().block_on(async move {
        let mut client = jobs_client(url, token)
            .await
            .map_err(ClusterError::Resource)?;
        let stream = client
            .solve(v1::SolveRequest { spec: Some(spec) })
            .await
            .map_err(call_error)?
            .into_inner();
        follow(&mut client, stream, &cancel).await
    })
}

/// Follows a job's (or solve's) event stream to its result, logging the events; the first
/// Ctrl-C (`cancel`) sends `Cancel` and keeps waiting for the (cancelled) result.
async fn follow(
    client: &mut Client,
    mut stream: tonic::Streaming<v1::JobEvent>,
    cancel: &AtomicBool,
) -> Result<serde_json::Value, ClusterError> {
    let mut job = String::new();
    let mut cancel_sent = false;
    loop {
        let next = tokio::select! {
            m = stream.message() => m,
            _ = tokio::time::sleep(Duration::from_millis(50)) => {
                if cancel.load(Ordering::Relaxed) && !cancel_sent && !job.is_empty() {
                    cancel_sent = true;
                    let _ = client.cancel(v1::CancelRequest { job_id: job.clone() }).await;
                }
                continue;
            }
        };
        let event = match next {
            Ok(Some(e)) => e,
            Ok(None) => {
                return Err(ClusterError::Resource(
                    "the coordinator closed the job's stream without a result".into(),
                ))
            }
            // A failed job ends its stream with the status of its error class.
            Err(s) => {
                let class = match s.code() {
                    tonic::Code::Cancelled => "cancelled",
                    code => plahx_proto::grpc::error_class(code),
                };
                let message = match s.code() {
                    tonic::Code::InvalidArgument | tonic::Code::Internal => s.message().to_string(),
                    _ => status_message(&s),
                };
                return Err(classify(class, message));
            }
        };
        if job.is_empty() {
            job = event.job_id.clone();
        }
        match event.kind {
            Some(Kind::Result(r)) => {
                if !r.error.is_empty() {
                    return Err(classify(&r.error_class, r.error));
                }
                return serde_json::from_str(&r.report_json)
                    .map_err(|e| ClusterError::Internal(format!("unreadable report: {e}")));
            }
            Some(kind) => log_event(&event.job_id, event.seconds, &kind),
            None => {}
        }
    }
}

fn log_event(job: &str, seconds: f64, kind: &Kind) {
    match kind {
        Kind::Accepted(a) => tracing::info!(
            job,
            "accepted: |A| = {}, |F| = {}, workers {:?}",
            a.ground_actions,
            a.ground_facts,
            a.workers
        ),
        Kind::Generation(g) => tracing::info!(
            job,
            "generation {}: f_global {}, archive {}",
            g.generation,
            bound_text(g.f_global),
            g.archive
        ),
        Kind::Plan(p) => tracing::info!(
            job,
            "plan of cost {} from island {} (generation {})",
            p.cost,
            p.island,
            p.generation
        ),
        Kind::Worker(w) => tracing::info!(
            "worker {} {} ({}) at {seconds:.2}s",
            w.worker,
            w.change,
            w.detail
        ),
        Kind::Solve(s) if s.plan_job.is_empty() => tracing::info!(job, "{}", s.stage),
        Kind::Solve(s) => tracing::info!(
            job,
            "Z #{} checked; planning it as job {}:\n{}",
            s.attempt,
            s.plan_job,
            s.z.trim_end()
        ),
        Kind::Result(_) => {}
    }
}

fn bound_text(b: u32) -> String {
    if b == u32::MAX {
        "∞".into()
    } else {
        b.to_string()
    }
}
