//! The job queue's scheduler: workers pull jobs as they free up. A job starts when a worker
//! is free and takes that worker; a spread job then claims every other free worker it can use
//! (see `job::run`). Jobs queued while no worker is connected at all fail after the
//! coordinator's `worker_wait`; while workers exist but are busy, jobs wait.

use crate::job;
use crate::journal::JobOutcome;
use crate::state::Shared;
use std::sync::Arc;
use std::time::Duration;

/// Runs forever: start what can start, then sleep until something changes.
pub async fn schedule(shared: Arc<Shared>) {
    loop {
        start_ready(&shared);
        fail_stale(&shared);
        tokio::select! {
            _ = shared.wake.notified() => {}
            _ = tokio::time::sleep(Duration::from_millis(250)) => {}
        }
    }
}

fn start_ready(shared: &Arc<Shared>) {
    while shared.has_queued() {
        let Some(worker) = shared.registry().free().into_iter().next() else {
            return;
        };
        let Some((id, spec, inbox, cancel)) = shared.start_next() else {
            return;
        };
        shared.registry().claim(&worker.id, &id);
        tracing::info!(job = %id, worker = %worker.name, "job started");
        let shared = shared.clone();
        tokio::task::spawn_blocking(move || {
            let outcome = job::run(shared.clone(), id.clone(), spec, inbox, cancel, worker.id);
            shared.finish_job(&id, outcome);
        });
    }
}

fn fail_stale(shared: &Shared) {
    if !shared.registry().live().is_empty() {
        return;
    }
    let patience = shared.options.worker_wait;
    for id in shared.waiting_longer_than(patience) {
        tracing::warn!(job = %id, "no worker for {:.0} s; the job fails", patience.as_secs_f64());
        shared.fail_queued(
            &id,
            JobOutcome {
                report_json: String::new(),
                error: format!(
                    "no worker is connected (waited {:.0} s); start one with `plahx worker --coordinator URL`",
                    patience.as_secs_f64()
                ),
                error_class: "resource".into(),
            },
        );
    }
}
