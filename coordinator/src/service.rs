//! The coordinator's two gRPC services on one port: `Cluster` for workers, `Jobs` for
//! clients.

use crate::job;
use crate::journal::JobOutcome;
use crate::registry::{Outbox, Transport};
use crate::state::{JobInput, Shared};
use plahx_proto::host::HostId;
use plahx_proto::v1::{
    self, cluster_server::Cluster, jobs_server::Jobs, worker_message::Body as W,
};
use plahx_proto::PROTOCOL_VERSION;
use std::pin::Pin;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use tokio::sync::mpsc;
use tokio_stream::wrappers::UnboundedReceiverStream;
use tokio_stream::{Stream, StreamExt};
use tonic::{Request, Response, Status, Streaming};

type Out<T> = Pin<Box<dyn Stream<Item = Result<T, Status>> + Send + 'static>>;

/// `Cluster`: workers join and exchange generation messages.
#[derive(Clone)]
pub struct ClusterService {
    pub shared: Arc<Shared>,
}

#[tonic::async_trait]
impl Cluster for ClusterService {
    async fn join(
        &self,
        request: Request<v1::JoinRequest>,
    ) -> Result<Response<v1::JoinReply>, Status> {
        let r = request.into_inner();
        if r.protocol_version != PROTOCOL_VERSION {
            return Err(Status::failed_precondition(format!(
                "protocol version {} is not this coordinator's {PROTOCOL_VERSION}: run the same plahx release on both",
                r.protocol_version
            )));
        }
        let opts = &self.shared.options;
        let same_host = !r.host_id.is_empty() && r.host_id == HostId::current().as_str();
        let transport = match r.transport.as_str() {
            "grpc" => Transport::Grpc,
            "shm" if !same_host => {
                return Err(Status::failed_precondition(
                    "--transport shm needs the worker on the coordinator's host (host ids differ); use grpc or auto",
                ))
            }
            "shm" if self.shared.shm.is_none() => {
                return Err(Status::failed_precondition("this coordinator has shared memory switched off"))
            }
            "shm" => Transport::Shm,
            "auto" | "" => {
                if same_host && self.shared.shm.is_some() {
                    Transport::Shm
                } else {
                    Transport::Grpc
                }
            }
            other => return Err(Status::invalid_argument(format!("unknown transport `{other}`"))),
        };
        let name = if r.name.is_empty() {
            format!("pid{}", r.pid)
        } else {
            r.name
        };
        let id = self
            .shared
            .registry()
            .join(name.clone(), r.host_id, r.threads, transport);
        tracing::info!(worker = %id, %name, transport = transport.name(), threads = r.threads, "worker joined");
        Ok(Response::new(v1::JoinReply {
            protocol_version: PROTOCOL_VERSION,
            worker_id: id.clone(),
            transport: transport.name().into(),
            shm: match (&self.shared.shm, transport) {
                (Some(config), Transport::Shm) => {
                    Some(crate::shm::offer(config, &opts.cluster, &id))
                }
                _ => None,
            },
            zenoh_endpoint: opts.zenoh_listen.map(|a| a.to_string()).unwrap_or_default(),
            cluster: opts.cluster.clone(),
            heartbeat_ms: opts.heartbeat.as_millis() as u32,
            lease_ms: opts.lease.as_millis() as u32,
        }))
    }

    type ExchangeStream = Out<v1::CoordinatorMessage>;

    async fn exchange(
        &self,
        request: Request<Streaming<v1::WorkerMessage>>,
    ) -> Result<Response<Self::ExchangeStream>, Status> {
        let mut inbound = request.into_inner();
        let first = inbound
            .message()
            .await?
            .ok_or_else(|| Status::invalid_argument("empty stream"))?;
        let Some(W::Hello(hello)) = first.body else {
            return Err(Status::invalid_argument("the first message must be Hello"));
        };
        let id = hello.worker_id;
        let (tx, rx) = mpsc::unbounded_channel();
        let transport = self
            .shared
            .registry()
            .get(&id)
            .map(|w| w.transport)
            .ok_or_else(|| {
                Status::not_found(format!("no joined worker `{id}`: call Join first"))
            })?;
        let shm = if transport == Transport::Shm {
            match crate::shm::open(&self.shared, &id) {
                Ok(link) => Some(link),
                Err(e) => return Err(Status::unavailable(format!("shared memory: {e}"))),
            }
        } else {
            None
        };
        let outbox = Outbox::new(tx, shm);
        if !self.shared.registry().attach(&id, outbox) {
            return Err(Status::already_exists(format!(
                "worker `{id}` is already attached"
            )));
        }
        self.shared.worker_ready(&id);
        let shared = self.shared.clone();
        tokio::spawn(async move {
            let why = loop {
                match inbound.message().await {
                    Ok(Some(msg)) => handle(&shared, &id, msg, Transport::Grpc),
                    Ok(None) => break "it left".to_string(),
                    Err(e) => break format!("its stream failed: {}", e.message()),
                }
            };
            shared.worker_lost(&id, &why);
        });
        Ok(Response::new(Box::pin(UnboundedReceiverStream::new(rx))))
    }
}

/// One message from a worker, over gRPC or decoded from shared memory (`via`).
pub fn handle(shared: &Shared, worker: &str, msg: v1::WorkerMessage, via: Transport) {
    shared.registry().touch(worker);
    match msg.body {
        Some(W::StepDone(done)) => {
            let job = done.job_id.clone();
            shared.route(
                &job,
                JobInput::StepDone {
                    worker: worker.into(),
                    done,
                    via,
                },
            );
        }
        Some(W::JobDone(done)) => {
            let job = done.job_id.clone();
            shared.route(
                &job,
                JobInput::JobDone {
                    worker: worker.into(),
                    done,
                },
            );
        }
        Some(W::JobFailed(failed)) => {
            let job = failed.job_id.clone();
            shared.route(
                &job,
                JobInput::JobFailed {
                    worker: worker.into(),
                    failed,
                },
            );
        }
        Some(W::Ping(p)) => {
            if let Some(o) = shared.registry().get(worker).and_then(|w| w.outbox.clone()) {
                o.data(v1::coordinator_message::Body::Pong(p));
            }
        }
        Some(W::Idle(idle)) => {
            let job = idle.job_id.clone();
            let worker = worker.into();
            shared.route(&job, JobInput::Idle { worker, idle });
        }
        Some(W::Lend(lend)) => {
            let job = lend.job_id.clone();
            let worker = worker.into();
            shared.route(&job, JobInput::Lend { worker, lend });
        }
        Some(W::Returned(returned)) => {
            let job = returned.job_id.clone();
            let worker = worker.into();
            shared.route(&job, JobInput::Returned { worker, returned });
        }
        Some(W::Heartbeat(_)) => {}
        Some(W::Hello(_)) | None => tracing::warn!(worker, "unexpected message ignored"),
    }
}

/// `Jobs`: clients submit, cancel, watch, ask.
#[derive(Clone)]
pub struct JobsService {
    pub shared: Arc<Shared>,
}

/// What ends a job's Submit stream: its result, or for a failed job the status its error class
/// maps to (`plahx_proto::grpc::job_error_status`). Watchers get the result event either way.
fn final_event(job: &str, o: &JobOutcome) -> Result<v1::JobEvent, Status> {
    if o.error.is_empty() {
        Ok(result_event(job, o))
    } else {
        Err(plahx_proto::grpc::job_error_status(
            &o.error_class,
            &o.error,
        ))
    }
}

pub(crate) fn result_event(job: &str, o: &JobOutcome) -> v1::JobEvent {
    v1::JobEvent {
        job_id: job.to_string(),
        seconds: 0.0,
        kind: Some(v1::job_event::Kind::Result(v1::JobResult {
            report_json: o.report_json.clone(),
            error: o.error.clone(),
            error_class: o.error_class.clone(),
        })),
    }
}

#[tonic::async_trait]
impl Jobs for JobsService {
    type SubmitStream = Out<v1::JobEvent>;

    async fn submit(
        &self,
        request: Request<v1::SubmitRequest>,
    ) -> Result<Response<Self::SubmitStream>, Status> {
        let r = request.into_inner();
        let spec = r
            .spec
            .ok_or_else(|| Status::invalid_argument("missing `spec`"))?;
        if !matches!(spec.planner.as_str(), "plahx" | "astar" | "gbfs")
            // Fast Downward configurations: the worker knows them (and names an unknown one).
            && !spec.planner.starts_with("fd-")
        {
            return Err(Status::invalid_argument(format!(
                "unknown planner `{}`",
                spec.planner
            )));
        }
        let job = if r.job_id.is_empty() {
            job::job_id(&spec)
        } else {
            r.job_id
        };
        let (tx, rx) = mpsc::unbounded_channel();
        if let Some(done) = self.shared.finished(&job) {
            tracing::info!(%job, "finished before (state directory): returning the journaled result");
            let _ = tx.send(final_event(&job, &done));
            return Ok(Response::new(Box::pin(UnboundedReceiverStream::new(rx))));
        }
        // Subscribe before queueing, so no event of the job is missed.
        let mut events = self.shared.events.subscribe();
        let mut outcome = self.shared.submit(&job, spec, true);
        let shared = self.shared.clone();
        let detach = r.detach;
        tokio::spawn(async move {
            let mut gone = false;
            let result = loop {
                tokio::select! {
                    changed = outcome.changed() => {
                        let done = outcome.borrow().clone();
                        match (changed, done) {
                            (_, Some(done)) => break done,
                            (Err(_), None) => {
                                break job::JobError::Internal("the job vanished".into()).outcome()
                            }
                            (Ok(()), None) => {}
                        }
                    }
                    ev = events.recv() => {
                        // The result is sent below, once, with this request's view of it.
                        let mine = matches!(&ev, Ok(ev) if (ev.job_id == job || ev.job_id.is_empty())
                            && !matches!(ev.kind, Some(v1::job_event::Kind::Result(_))));
                        if let (true, Ok(ev)) = (mine, ev) {
                            let _ = tx.send(Ok(ev));
                        }
                    }
                    _ = tx.closed(), if !gone => {
                        // The client went away (Ctrl-C, a killed process).
                        gone = true;
                        if !detach {
                            shared.cancel_job(&job);
                        }
                    }
                }
            };
            let _ = tx.send(final_event(&job, &result));
        });
        Ok(Response::new(Box::pin(UnboundedReceiverStream::new(rx))))
    }

    async fn cancel(
        &self,
        request: Request<v1::CancelRequest>,
    ) -> Result<Response<v1::CancelReply>, Status> {
        let id = request.into_inner().job_id;
        let cancelled = self.shared.cancel_job(&id) || self.shared.solves.cancel(&self.shared, &id);
        Ok(Response::new(v1::CancelReply { cancelled }))
    }

    type SolveStream = Out<v1::JobEvent>;

    async fn solve(
        &self,
        request: Request<v1::SolveRequest>,
    ) -> Result<Response<Self::SolveStream>, Status> {
        let spec = request
            .into_inner()
            .spec
            .ok_or_else(|| Status::invalid_argument("missing `spec`"))?;
        let input = crate::solve::read_request(spec).map_err(Status::invalid_argument)?;
        let (id, control) = self.shared.solves.begin();
        let (tx, rx) = mpsc::unbounded_channel();
        // Subscribed before the solve starts, so none of its events is missed.
        let mut events = self.shared.events.subscribe();
        let shared = self.shared.clone();
        let runtime = tokio::runtime::Handle::current();
        let solve = {
            let (shared, id, control) = (shared.clone(), id.clone(), control.clone());
            tokio::task::spawn_blocking(move || {
                crate::solve::run(&shared, &id, input, &control, runtime)
            })
        };
        tokio::spawn(async move {
            let mut solve = solve;
            let mut plan_jobs = std::collections::HashSet::new();
            let mut gone = false;
            let outcome = loop {
                tokio::select! {
                    done = &mut solve => break done.unwrap_or_else(|e| {
                        job::JobError::Internal(format!("the solve failed: {e}")).outcome()
                    }),
                    ev = events.recv() => {
                        let Ok(ev) = ev else { continue };
                        if let (true, Some(v1::job_event::Kind::Solve(s))) = (ev.job_id == id, &ev.kind) {
                            plan_jobs.insert(s.plan_job.clone());
                        }
                        // The plan jobs' results are part of the solve's report, sent below.
                        let mine = (ev.job_id == id || ev.job_id.is_empty() || plan_jobs.contains(&ev.job_id))
                            && !matches!(ev.kind, Some(v1::job_event::Kind::Result(_)));
                        if mine {
                            let _ = tx.send(Ok(ev));
                        }
                    }
                    _ = tx.closed(), if !gone => {
                        gone = true;
                        shared.solves.cancel(&shared, &id);
                    }
                }
            };
            shared.solves.end(&id);
            shared.announce_end(&id, &outcome);
            let _ = tx.send(final_event(&id, &outcome));
        });
        Ok(Response::new(Box::pin(UnboundedReceiverStream::new(rx))))
    }

    type WatchStream = Out<v1::JobEvent>;

    async fn watch(
        &self,
        request: Request<v1::WatchRequest>,
    ) -> Result<Response<Self::WatchStream>, Status> {
        let job = request.into_inner().job_id;
        let events = tokio_stream::wrappers::BroadcastStream::new(self.shared.events.subscribe());
        let stream = events.filter_map(move |e| match e {
            Ok(ev) if job.is_empty() || ev.job_id == job || ev.job_id.is_empty() => Some(Ok(ev)),
            _ => None,
        });
        Ok(Response::new(Box::pin(stream)))
    }

    async fn status(
        &self,
        _: Request<v1::StatusRequest>,
    ) -> Result<Response<v1::StatusReply>, Status> {
        let workers = self
            .shared
            .registry()
            .live()
            .into_iter()
            .map(|w| v1::WorkerInfo {
                id: w.id,
                name: w.name,
                transport: w.transport.name().into(),
                threads: w.threads,
                host_id: w.host_id,
                islands: 0,
                jobs: Vec::new(),
            })
            .collect();
        Ok(Response::new(v1::StatusReply {
            protocol_version: PROTOCOL_VERSION,
            workers,
            jobs_running: self.shared.running_jobs() as u32,
            jobs_queued: self.shared.queued_jobs() as u32,
            // With a journal: every job it holds as finished (this life and earlier ones).
            jobs_finished: match self.shared.journal() {
                Some(j) => j.finished_count() as u32,
                None => self.shared.finished.load(Ordering::Relaxed),
            },
        }))
    }
}
