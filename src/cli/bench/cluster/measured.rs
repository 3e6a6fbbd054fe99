//! The `simulate` section's inputs, measured here: one in-process run of the whole-run task
//! whose islands are evolved one at a time and timed ([`TimedArchipelago`]), with each
//! island's `Step` and `StepDone` share encoded, decoded and converted as the coordinator
//! and the workers do. The one-way message cost comes from the `roundtrip` section's gRPC
//! rows. [`super::simulate`] then plays the cluster at 1…512 workers.

use super::roundtrip::OneWay;
use super::simulate::{self, Measured, Study};
use super::task::BenchTask;
use super::ClusterArgs;
use plahx_core::ground::{ground_with, GroundOptions, GroundTask};
use plahx_core::pddl::parse_task;
use plahx_core::plahx::{
    evolve_islands, island_sizes, Archipelago, Driver, GenerationStep, Island, IslandContext,
    IslandId, IslandReport, Mailbox, PlahxConfig, PlahxError, RunLimits,
};
use plahx_proto::convert::step_to_wire;
use plahx_proto::v1;
use prost::Message;
use serde::Serialize;
use std::time::Instant;

/// The section's result: what was measured and what the simulation made of it.
#[derive(Serialize)]
pub struct Simulation {
    task: String,
    measured_generations: usize,
    measured_islands: usize,
    inputs: Measured,
    /// Where the one-way message cost came from.
    latency_from: &'static str,
    study: Study,
}

impl Simulation {
    pub fn print(&self) {
        let times: Vec<f64> = self
            .inputs
            .island_seconds
            .iter()
            .flatten()
            .copied()
            .collect();
        let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
        println!(
            "simulated scaling: {} islands × {} generations of {} measured (island generation \
             mean {:.2} ms); per island Step {:.0} B, StepDone {:.0} B; coordinator {:.1} µs per \
             send, {:.1} µs per report, driver {:.1} µs per island; one-way {:.1} µs + {:.3} ns/B \
             ({})",
            self.measured_islands,
            self.measured_generations,
            self.task,
            mean * 1e3,
            self.inputs.step_bytes_per_island,
            self.inputs.done_bytes_per_island,
            self.inputs.send_seconds_per_message * 1e6,
            self.inputs.receive_seconds_per_island * 1e6,
            self.inputs.driver_seconds_per_island * 1e6,
            self.inputs.latency_seconds * 1e6,
            self.inputs.seconds_per_byte * 1e9,
            self.latency_from,
        );
        self.study.print();
    }
}

pub fn simulate(args: &ClusterArgs, one_way: Option<OneWay>) -> Result<Simulation, String> {
    let one_way = one_way.ok_or(
        "simulate needs the roundtrip section's gRPC figures: run it too (--sections \
         roundtrip,simulate)",
    )?;
    let task = ground(&args.task)?;
    let config = run_config(args)?;
    eprintln!("bench cluster: timing islands one by one on {}", args.task);
    let timings = time_run(&task, &config).map_err(|e| e.to_string())?;
    let inputs = Measured {
        island_seconds: timings.island_seconds.clone(),
        step_bytes_per_island: timings.mean(|s| s.step_bytes),
        done_bytes_per_island: timings.mean(|s| s.done_bytes),
        send_seconds_per_message: timings.mean(|s| s.encode_seconds),
        receive_seconds_per_island: timings.mean(|s| s.decode_seconds),
        driver_seconds_per_island: timings.driver_seconds
            / (timings.generations().max(1) * config.islands.max(1)) as f64,
        latency_seconds: one_way.latency_seconds,
        seconds_per_byte: one_way.seconds_per_byte,
    };
    let study = simulate::study(
        &inputs,
        &args.sim_workers,
        args.sim_islands_per_worker,
        1,
        args.sim_generations,
        config.seed,
    );
    Ok(Simulation {
        task: args.task.to_string(),
        measured_generations: timings.generations(),
        measured_islands: config.islands,
        inputs,
        latency_from: "half the gRPC p50 round trip on loopback, 64 B and 64 KiB",
        study,
    })
}

fn ground(task: &BenchTask) -> Result<GroundTask, String> {
    let (d, p) = task.sources()?;
    let (lifted, _) = parse_task(&d, &p).map_err(|e| e.to_string())?;
    Ok(ground_with(&lifted, &GroundOptions::default()))
}

fn run_config(args: &ClusterArgs) -> Result<PlahxConfig, String> {
    let text = match &args.run_config {
        Some(f) => std::fs::read_to_string(f).map_err(|e| format!("{}: {e}", f.display()))?,
        None => super::runs::LONG_RUN.to_string(),
    };
    let mut config: PlahxConfig = toml::from_str(&text).map_err(|e| e.to_string())?;
    config.threads = 1;
    Ok(config)
}

/// One island's share of one generation, as the cluster would carry it.
struct IslandSample {
    step_bytes: f64,
    done_bytes: f64,
    /// Coordinator: encoding this island's Step share.
    encode_seconds: f64,
    /// Coordinator: decoding and converting this island's report and snapshot.
    decode_seconds: f64,
}

#[derive(Default)]
struct Timings {
    island_seconds: Vec<Vec<f64>>,
    samples: Vec<IslandSample>,
    /// Time between one `evolve` returning and the next being called: the driver's work.
    driver_seconds: f64,
}

impl Timings {
    fn generations(&self) -> usize {
        self.island_seconds.len()
    }

    fn mean(&self, f: impl Fn(&IslandSample) -> f64) -> f64 {
        self.samples.iter().map(f).sum::<f64>() / self.samples.len().max(1) as f64
    }
}

fn time_run(task: &GroundTask, config: &PlahxConfig) -> Result<Timings, PlahxError> {
    config.check()?;
    let driver = Driver::new(task, config, &RunLimits::default());
    let ctx = IslandContext::with_guidance(task, config, driver.guidance().clone());
    let islands = island_sizes(config.population, config.islands)
        .into_iter()
        .enumerate()
        .map(|(k, size)| Island::new(k as IslandId, size, &ctx))
        .collect();
    let mut timed = TimedArchipelago {
        ctx: &ctx,
        islands,
        timings: Timings::default(),
        returned: None,
    };
    driver.run(&mut timed)?;
    Ok(timed.timings)
}

/// Every island in this process, evolved one at a time so that each is timed alone.
struct TimedArchipelago<'c, 't> {
    ctx: &'c IslandContext<'t>,
    islands: Vec<Island>,
    timings: Timings,
    returned: Option<Instant>,
}

impl Archipelago for TimedArchipelago<'_, '_> {
    fn island_ids(&self) -> Vec<IslandId> {
        self.islands.iter().map(|i| i.id).collect()
    }

    fn evolve(
        &mut self,
        step: &GenerationStep,
        mut mail: Mailbox,
    ) -> Result<Vec<IslandReport>, PlahxError> {
        if let Some(t) = self.returned.take() {
            self.timings.driver_seconds += t.elapsed().as_secs_f64();
        }
        let mut seconds = Vec::with_capacity(self.islands.len());
        let mut reports = Vec::with_capacity(self.islands.len());
        for island in &mut self.islands {
            let mine: Mailbox = mail
                .remove(&island.id)
                .map(|m| (island.id, m))
                .into_iter()
                .collect();
            let encode = Instant::now();
            let wire = step_to_wire("bench", step, &[island.id], mine.clone());
            let step_bytes = wire.encode_to_vec();
            let encode_seconds = encode.elapsed().as_secs_f64();
            let started = Instant::now();
            let mut report = evolve_islands(self.ctx, vec![&mut *island], step, mine);
            seconds.push(started.elapsed().as_secs_f64());
            let report = report.pop().expect("one island, one report");
            let (done_bytes, decode_seconds) = round_trip_report(island, &report, step)?;
            self.timings.samples.push(IslandSample {
                step_bytes: step_bytes.len() as f64,
                done_bytes: done_bytes as f64,
                encode_seconds,
                decode_seconds,
            });
            reports.push(report);
        }
        self.timings.island_seconds.push(seconds);
        self.returned = Some(Instant::now());
        Ok(reports)
    }
}

/// Encodes the island's report and snapshot as a worker would, then times what the
/// coordinator does with them: decode, convert (which checks every field) and keep.
fn round_trip_report(
    island: &Island,
    report: &IslandReport,
    step: &GenerationStep,
) -> Result<(usize, f64), PlahxError> {
    let done = v1::StepDone {
        job_id: "bench".into(),
        generation: step.generation,
        reports: vec![report.clone().into()],
        snapshots: vec![v1::IslandSnapshot {
            island: island.id,
            generation: step.generation,
            state: island.snapshot(),
        }],
        busy_seconds: 0.0,
    };
    let bytes = done.encode_to_vec();
    let started = Instant::now();
    let decoded = v1::StepDone::decode(bytes.as_slice())
        .map_err(|e| PlahxError::Transport(format!("StepDone: {e}")))?;
    for r in decoded.reports {
        IslandReport::try_from(r).map_err(|e| PlahxError::Transport(e.to_string()))?;
    }
    std::hint::black_box(decoded.snapshots);
    Ok((bytes.len(), started.elapsed().as_secs_f64()))
}
