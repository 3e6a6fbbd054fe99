//! A job's islands on this worker: one thread owns the ground task, the islands and a rayon
//! pool, and runs each `Step` the coordinator sends, answering with reports and snapshots.
//!
//! Steps may overtake the assignment of the islands they name (shared memory and gRPC are
//! separate pipes): a step waits until every island it names is here.

use plahx_core::ground::GroundTask;
use plahx_core::plahx::{evolve_islands, Island, IslandContext, IslandId, PlahxConfig};
use plahx_proto::convert::step_from_wire;
use plahx_proto::v1::{self, worker_message::Body as W};
use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;
use std::sync::mpsc::Receiver;
use std::sync::Arc;
use std::time::Instant;

/// What the network side tells a job thread.
pub enum JobCommand {
    Assign(v1::AssignIslands),
    Step(v1::Step),
    End,
}

/// Where a job thread's messages go: generation answers over the data transport, failures
/// over gRPC.
#[derive(Clone)]
pub struct JobOut {
    pub data: Arc<dyn Fn(v1::WorkerMessage) + Send + Sync>,
    pub control: Arc<dyn Fn(v1::WorkerMessage) + Send + Sync>,
}

fn message(body: W) -> v1::WorkerMessage {
    v1::WorkerMessage { body: Some(body) }
}

/// Runs a spread job until `End` or the channel closes.
pub fn run(
    first: v1::AssignIslands,
    commands: Receiver<JobCommand>,
    out: JobOut,
    threads: usize,
    cancel: Arc<AtomicBool>,
) {
    let job = first.job_id.clone();
    let fail = |reason: String| {
        tracing::error!(%job, "{reason}");
        (out.control)(message(W::JobFailed(v1::JobFailed {
            job_id: job.clone(),
            reason,
        })));
    };
    let task: GroundTask = match postcard::from_bytes(&first.ground_task) {
        Ok(t) => t,
        Err(e) => return fail(format!("the ground task does not decode: {e}")),
    };
    let mut config = match PlahxConfig::from_toml(&first.config_toml) {
        Ok(c) => c,
        Err(e) => return fail(format!("the configuration does not read: {e}")),
    };
    // The worker's own thread count; it does not change results (see DESIGN.md).
    config.threads = threads.max(1);
    let mut ctx = IslandContext::new(&task, &config).with_cancel(cancel);
    ctx.parallel = threads > 1;
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
    {
        Ok(p) => p,
        Err(e) => return fail(format!("cannot start {threads} threads: {e}")),
    };
    let mut islands: BTreeMap<IslandId, Island> = BTreeMap::new();
    if let Err(e) = adopt(&mut islands, first, &ctx) {
        return fail(e);
    }
    let mut held: Vec<v1::Step> = Vec::new();
    while let Ok(cmd) = commands.recv() {
        match cmd {
            JobCommand::Assign(a) => {
                if let Err(e) = adopt(&mut islands, a, &ctx) {
                    return fail(e);
                }
            }
            JobCommand::Step(s) => held.push(s),
            JobCommand::End => return,
        }
        while let Some(at) = held
            .iter()
            .position(|s| s.islands.iter().all(|i| islands.contains_key(i)))
        {
            let step = held.remove(at);
            match run_step(&ctx, &pool, &mut islands, step) {
                Ok(done) => (out.data)(message(W::StepDone(done))),
                Err(e) => return fail(e),
            }
        }
    }
}

/// Takes in fresh and restored islands.
fn adopt(
    islands: &mut BTreeMap<IslandId, Island>,
    a: v1::AssignIslands,
    ctx: &IslandContext,
) -> Result<(), String> {
    for f in a.fresh {
        islands.insert(f.island, Island::new(f.island, f.size as usize, ctx));
    }
    for s in a.restored {
        let island = Island::restore(&s.state, ctx).map_err(|e| e.to_string())?;
        if island.id != s.island {
            return Err(format!(
                "snapshot of island {} claims to be island {}",
                s.island, island.id
            ));
        }
        islands.insert(s.island, island);
    }
    Ok(())
}

fn run_step(
    ctx: &IslandContext,
    pool: &rayon::ThreadPool,
    islands: &mut BTreeMap<IslandId, Island>,
    step: v1::Step,
) -> Result<v1::StepDone, String> {
    let started = Instant::now();
    let (gs, mail) = step_from_wire(&step).map_err(|e| format!("malformed step: {e}"))?;
    let chosen: Vec<&mut Island> = islands
        .iter_mut()
        .filter(|(id, _)| step.islands.contains(id))
        .map(|(_, isl)| isl)
        .collect();
    let reports = pool.install(|| evolve_islands(ctx, chosen, &gs, mail));
    let snapshots = step
        .islands
        .iter()
        .filter_map(|i| islands.get(i))
        .map(|isl| v1::IslandSnapshot {
            island: isl.id,
            generation: gs.generation,
            state: isl.snapshot(),
        })
        .collect();
    Ok(v1::StepDone {
        job_id: step.job_id,
        generation: gs.generation,
        reports: reports.into_iter().map(Into::into).collect(),
        snapshots,
        busy_seconds: started.elapsed().as_secs_f64(),
    })
}

/// Runs a whole job (`RunJob`): ground, plan and validate here; the report as JSON.
pub fn run_whole(
    spec: v1::JobSpec,
    threads: usize,
    cancel: Arc<AtomicBool>,
) -> Result<String, String> {
    use plahx_core::pddl::{parse_task, SourceFile};
    use plahx_core::plahx::RunLimits;
    use plahx_core::planner::{plahx_and_validate, search_and_validate, Algorithm};
    use plahx_core::search::{Limits, SearchOptions};
    use std::time::Duration;
    if crate::fast_downward::configuration(&spec.planner).is_some() {
        return crate::fast_downward::run_job(&spec, &cancel);
    }
    let started = Instant::now();
    let d = SourceFile::new(spec.domain_name.clone(), spec.domain_pddl.clone());
    let p = SourceFile::new(spec.problem_name.clone(), spec.problem_pddl.clone());
    let (lifted, _) = parse_task(&d, &p).map_err(|e| e.to_string())?;
    let task = plahx_core::ground::ground_with(
        &lifted,
        &plahx_core::ground::GroundOptions {
            mutex_pruning: !spec.no_mutex_pruning,
            ..Default::default()
        },
    );
    let time = spec.time_limit_s.map(Duration::from_secs_f64);
    let report = if spec.planner == "plahx" {
        let mut config = PlahxConfig::from_toml(&spec.config_toml).map_err(|e| e.to_string())?;
        config.threads = threads.max(1);
        let limits = RunLimits {
            time,
            cancel: Some(cancel),
        };
        plahx_and_validate(&lifted, &task, &config, &limits, started).map_err(|e| e.to_string())?
    } else {
        let algorithm: Algorithm = spec.planner.parse()?;
        let heuristic = if spec.heuristic.is_empty() {
            "ff"
        } else {
            &spec.heuristic
        };
        let options = SearchOptions {
            limits: Limits {
                time,
                expansions: spec.node_limit,
                memory_bytes: spec.memory_limit_mib.map(|m| (m as usize) << 20),
            },
            cancel: Some(cancel),
            preferred_operators: algorithm == Algorithm::Gbfs,
            ..SearchOptions::default()
        };
        search_and_validate(
            &lifted,
            &task,
            algorithm,
            heuristic.parse()?,
            &options,
            started,
        )
    };
    serde_json::to_string(&report).map_err(|e| e.to_string())
}
