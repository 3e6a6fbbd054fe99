//! What every benchmark subcommand shares: finding the benchmark instances (`../shared`),
//! running Fast Downward as the reference planner (found and run as the workers do, its plans
//! checked by our validator), CPU clocks and medians.

use plahx_core::pddl::SourceFile;
use plahx_core::planner::Status;
use plahx_core::search::LimitKind;
use plahx_worker::fast_downward;
pub use plahx_worker::fast_downward::FastDownward;
use std::path::{Path, PathBuf};

/// CPU seconds of the calling thread (our planners are single-threaded per run).
pub fn thread_cpu_seconds() -> f64 {
    // SAFETY: clock_gettime only writes the timespec we pass; the clock id is a constant.
    unsafe {
        let mut t: libc::timespec = std::mem::zeroed();
        libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t);
        t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
    }
}

/// The median of a sample, `None` when empty.
pub fn median(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        (s[n / 2 - 1] + s[n / 2]) / 2.0
    })
}

/// The reference directory of benchmark instances: `--shared`, `$PLAHX_SHARED`,
/// `./../shared`, or `../shared` beside the repository this binary was built from. It must
/// hold `benchmarks/` (the IPC sets and generated tasks these benches default to).
pub fn shared_dir(arg: &Option<PathBuf>) -> Result<PathBuf, String> {
    let has_benchmarks = |d: &Path| d.join("benchmarks").is_dir();
    if let Some(d) = arg {
        return if has_benchmarks(d) {
            Ok(d.clone())
        } else {
            Err(format!(
                "--shared {}: no benchmarks/ directory in it",
                d.display()
            ))
        };
    }
    let mut candidates: Vec<PathBuf> = Vec::new();
    if let Some(d) = std::env::var_os("PLAHX_SHARED") {
        candidates.push(PathBuf::from(d));
    }
    candidates.push(PathBuf::from("..").join("shared"));
    candidates.push(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join("shared"),
    );
    candidates
        .iter()
        .find(|d| has_benchmarks(d))
        .cloned()
        .ok_or_else(|| {
            format!(
                "no benchmark directory found in any of {}; pass --shared DIR (a directory \
                 with benchmarks/ipc/…)",
                candidates
                    .iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
}

/// Fast Downward for a bench, found as a sweep's workers find it: `--fast-downward PATH`,
/// `$FAST_DOWNWARD`, the `up-fast-downward` package, and this repository's development venv.
pub fn fast_downward(arg: &Option<PathBuf>) -> Result<FastDownward, String> {
    fast_downward::locate(arg.as_deref()).map_err(|e| e.to_string())
}

/// One Fast Downward run of a bench, its plan checked by our validator.
#[derive(Clone, Debug, Default)]
pub struct FdResult {
    /// `solved`, `unsolvable`, `no plan`, `time limit`, `memory limit`, or `error`.
    pub status: String,
    pub length: Option<u64>,
    pub expanded: Option<u64>,
    /// Whether our validator accepted FD's plan (`None` without a plan).
    pub valid: Option<bool>,
    /// FD's own "Search time".
    pub search_s: Option<f64>,
    /// CPU seconds of the driver, translator and search.
    pub cpu_s: Option<f64>,
    pub error: Option<String>,
}

/// Runs Fast Downward configuration `planner` (`fd-lama-first`, `fd-astar-ff`, …; see
/// `plahx_worker::fast_downward::CONFIGURATIONS`) on two PDDL files with a time limit.
pub fn run_fd(
    fd: &FastDownward,
    planner: &str,
    domain: &Path,
    problem: &Path,
    timeout: f64,
) -> FdResult {
    let read = |p: &Path| {
        std::fs::read_to_string(p)
            .map(|t| SourceFile::new(p.display().to_string(), t))
            .map_err(|e| format!("{}: {e}", p.display()))
    };
    let solved = read(domain).and_then(|d| {
        let p = read(problem)?;
        let never = std::sync::atomic::AtomicBool::new(false);
        fast_downward::solve(fd, planner, &d, &p, Some(timeout), &never)
    });
    let (report, outcome) = match solved {
        Ok(r) => r,
        Err(e) => {
            return FdResult {
                status: "error".into(),
                error: Some(e),
                ..FdResult::default()
            }
        }
    };
    let had_plan = matches!(outcome.ending, fast_downward::Ending::Plan(_));
    let status = match report.status {
        Status::Solved => "solved",
        Status::Unsolvable => "unsolvable",
        Status::NoPlan => "no plan",
        Status::Limit if report.limit == Some(LimitKind::Memory) => "memory limit",
        Status::Limit => "time limit",
        _ => "error",
    };
    let solved = report.status == Status::Solved;
    FdResult {
        status: status.into(),
        length: solved.then_some(report.length as u64),
        expanded: Some(report.expanded),
        valid: had_plan.then_some(solved),
        search_s: Some(report.search_seconds),
        cpu_s: Some(outcome.cpu_seconds),
        error: report.reason,
    }
}
