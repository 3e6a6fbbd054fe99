//! `plahx bench cluster`: the cluster's measurements, one section each.
//!
//! Sections so far: `roundtrip` (a frame's round trip between two processes over shared
//! memory, gRPC and a raw TCP socket as the baseline) and `liveliness` (how fast the
//! coordinator's zenoh watch reports a worker killed with SIGKILL or stopped with SIGSTOP).
//! Every section returns a serialisable result; [`Report`] gathers them for `--json` and
//! prints each as a table otherwise. More sections (bound propagation, cluster overhead,
//! speedup, the simulated scaling study) plug in as further [`Section`] variants.

mod liveliness;
mod roundtrip;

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
        default_value = "roundtrip,liveliness"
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
    /// Extra shm rows where both ends poll this long before sleeping (0: no such rows).
    #[arg(long, default_value_t = 50)]
    spin_us: u64,
    /// SIGKILL and SIGSTOP trials of the liveliness section.
    #[arg(long, default_value_t = 5)]
    trials: usize,
    /// Lease announced by the token holder in the liveliness section, in milliseconds.
    #[arg(long, default_value_t = 1000)]
    lease_ms: u64,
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
}

/// Everything measured, for `--json`.
#[derive(Serialize, Default)]
struct Report {
    #[serde(skip_serializing_if = "Option::is_none")]
    roundtrip: Option<roundtrip::RoundTrips>,
    #[serde(skip_serializing_if = "Option::is_none")]
    liveliness: Option<liveliness::Detection>,
}

pub fn run(args: ClusterArgs) -> Exit {
    let mut report = Report::default();
    for section in &args.sections {
        let result = match section {
            Section::Roundtrip => roundtrip::measure(&args).map(|r| report.roundtrip = Some(r)),
            Section::Liveliness => liveliness::measure(&args).map(|r| report.liveliness = Some(r)),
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
