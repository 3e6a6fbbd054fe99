//! `plahx bench cluster`: the cluster's measurements, one section each.
//!
//! Sections:
//! - `roundtrip`: a frame's round trip between two processes over shared memory, gRPC and a
//!   raw TCP socket as the baseline;
//! - `liveliness`: how fast the coordinator's zenoh watch reports a worker killed with
//!   SIGKILL or stopped with SIGSTOP;
//! - `overhead`, `speedup`, `bound`: whole `plahx plan` runs in one process and on local
//!   clusters of one and two workers ([`runs`]);
//! - `simulate`: a discrete-event scaling study to 8, 64 and 512 workers, star against ring,
//!   fed with island times and message costs measured here ([`measured`], [`simulate`]).
//!
//! Every section returns a serialisable result; [`Report`] gathers them for `--json` and
//! prints each as a table otherwise.

mod liveliness;
mod measured;
mod roundtrip;
mod runs;
mod simulate;
mod task;

use crate::cli::Exit;
use clap::{Args, ValueEnum};
use serde::Serialize;

#[derive(Args, Debug)]
pub struct ClusterArgs {
    /// Sections to run (comma-separated).
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "roundtrip,liveliness,overhead,speedup,bound,simulate"
    )]
    sections: Vec<Section>,
    /// Round trips measured per transport and size (after the warm-up).
    #[arg(long, default_value_t = 10_000)]
    iterations: usize,
    /// Round trips before measuring (connections, page faults, segment growth).
    #[arg(long, default_value_t = 1_000)]
    warmup: usize,
    /// Frame sizes in bytes.
    #[arg(long, value_delimiter = ',', default_value = "64,65536")]
    sizes: Vec<usize>,
    /// How long the shm rows' receivers poll before they sleep, in µs [default: the daemons'
    /// `--shm-spin-us`]; `shm-nospin` rows, which sleep at once, come beside them unless 0.
    #[arg(long, default_value_t = plahx_proto::shm::DEFAULT_SPIN.as_micros() as u64)]
    spin_us: u64,
    /// SIGKILL and SIGSTOP trials of the liveliness section.
    #[arg(long, default_value_t = 5)]
    trials: usize,
    /// Lease announced by the token holder in the liveliness section, in milliseconds.
    #[arg(long, default_value_t = 1000)]
    lease_ms: u64,
    /// Task of the whole-run and simulate sections: `example:NAME` or `DOMAIN.pddl:PROBLEM.pddl`.
    #[arg(long, default_value = "example:gripper", value_parser = task::BenchTask::parse)]
    task: task::BenchTask,
    /// PLAHX configuration (TOML) of the whole runs [default: a fixed-effort run of 8
    /// generations over 4 islands of 16, no early stop].
    #[arg(long, value_name = "FILE")]
    run_config: Option<std::path::PathBuf>,
    /// Repeats of each whole-run setup (the median is reported).
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Transport of the whole runs' workers.
    #[arg(long, default_value = "shm", value_parser = ["shm", "grpc"])]
    transport: String,
    /// Worker counts of the simulated scaling study.
    #[arg(long, value_delimiter = ',', default_value = "1,2,8,64,512")]
    sim_workers: Vec<usize>,
    /// Islands per simulated worker.
    #[arg(long, default_value_t = 4)]
    sim_islands_per_worker: usize,
    /// Generations simulated per scenario.
    #[arg(long, default_value_t = 50)]
    sim_generations: usize,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
enum Section {
    /// Signal round trip p50/p99 over shm, gRPC and raw TCP.
    Roundtrip,
    /// zenoh liveliness: time from SIGKILL / SIGSTOP of a token holder to `Left`.
    Liveliness,
    /// `plan --cluster` on 1 worker against `plan` in one process (target ≤ 1.10×).
    Overhead,
    /// `plan --cluster` on 2 workers against 1 (target ≥ 1.7×).
    Speedup,
    /// From a cheaper plan's report to the lowered bound leaving for the other worker.
    Bound,
    /// Discrete-event scaling study: star against ring, to 512 workers.
    Simulate,
}

/// Everything measured, for `--json`.
#[derive(Serialize, Default)]
struct Report {
    #[serde(skip_serializing_if = "Option::is_none")]
    roundtrip: Option<roundtrip::RoundTrips>,
    #[serde(skip_serializing_if = "Option::is_none")]
    liveliness: Option<liveliness::Detection>,
    #[serde(skip_serializing_if = "Option::is_none")]
    runs: Option<runs::Runs>,
    #[serde(skip_serializing_if = "Option::is_none")]
    simulate: Option<measured::Simulation>,
}

pub fn run(args: ClusterArgs) -> Exit {
    let mut report = Report::default();
    let needs = runs::Needs {
        overhead: args.sections.contains(&Section::Overhead),
        speedup: args.sections.contains(&Section::Speedup),
        bound: args.sections.contains(&Section::Bound),
    };
    for section in &args.sections {
        let result = match section {
            Section::Roundtrip => roundtrip::measure(&args).map(|r| report.roundtrip = Some(r)),
            Section::Liveliness => liveliness::measure(&args).map(|r| report.liveliness = Some(r)),
            // The three whole-run sections share their runs: measured once, at the first.
            Section::Overhead | Section::Speedup | Section::Bound => match report.runs {
                Some(_) => Ok(()),
                None => runs::measure(&args, needs).map(|r| report.runs = Some(r)),
            },
            Section::Simulate => {
                let latency = report.roundtrip.as_ref().and_then(|r| r.one_way_model());
                measured::simulate(&args, latency).map(|s| report.simulate = Some(s))
            }
        };
        if let Err(e) = result {
            eprintln!("error: bench cluster {section:?}: {e}");
            return Exit::Failure;
        }
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&report).expect("the report serialises")
        );
    } else {
        if let Some(r) = &report.roundtrip {
            r.print();
        }
        if let Some(d) = &report.liveliness {
            d.print();
        }
        if let Some(r) = &report.runs {
            r.print();
        }
        if let Some(s) = &report.simulate {
            s.print();
        }
    }
    Exit::Success
}

/// p50, p99, mean and max of a sample of durations, in microseconds.
#[derive(Serialize, Clone, Debug)]
struct Percentiles {
    n: usize,
    p50: f64,
    p99: f64,
    mean: f64,
    max: f64,
}

impl Percentiles {
    fn of(mut micros: Vec<f64>) -> Percentiles {
        assert!(!micros.is_empty(), "no samples");
        micros.sort_by(f64::total_cmp);
        let at = |q: f64| micros[((micros.len() - 1) as f64 * q).round() as usize];
        Percentiles {
            n: micros.len(),
            p50: at(0.50),
            p99: at(0.99),
            mean: micros.iter().sum::<f64>() / micros.len() as f64,
            max: micros[micros.len() - 1],
        }
    }
}
