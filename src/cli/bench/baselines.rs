//! What every benchmark subcommand shares: finding `../shared`, running a reference planner
//! through `tools/run-baselines`, CPU clocks and medians.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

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

/// The reference directory: `--shared`, `$PLAHX_SHARED`, `./../shared`, or `../shared` beside
/// the repository this binary was built from.
pub fn shared_dir(arg: &Option<PathBuf>) -> Result<PathBuf, String> {
    let runner = |d: &Path| d.join("tools").join("run-baselines");
    if let Some(d) = arg {
        return if runner(d).is_file() {
            Ok(d.clone())
        } else {
            Err(format!(
                "{} has no tools/run-baselines (the Fast Downward runner)",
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
        .find(|d| runner(d).is_file())
        .cloned()
        .ok_or_else(|| {
            format!(
                "Fast Downward's runner tools/run-baselines was not found in any of {}; \
             pass --shared DIR (the reference material with benchmarks/ and tools/)",
                candidates
                    .iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
}

/// One `run-baselines DOMAIN PROBLEM OUT --planners PLANNER --timeout S` call; its JSON line
/// (keys: status, plan_length, expanded, valid, search_time_s, cpu_s, …).
pub fn run_baseline(
    shared: &Path,
    planner: &str,
    domain: &Path,
    problem: &Path,
    out_dir: &Path,
    timeout: f64,
) -> Result<Value, String> {
    let runner = shared.join("tools").join("run-baselines");
    let out = Command::new(&runner)
        .arg(domain)
        .arg(problem)
        .arg(out_dir)
        .args(["--planners", planner, "--timeout"])
        .arg(format!("{timeout}"))
        .output()
        .map_err(|e| format!("cannot run {}: {e}", runner.display()))?;
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .rev()
        .find_map(|l| {
            serde_json::from_str::<Value>(l)
                .ok()
                .filter(|v| v["planner"] == planner)
        })
        .ok_or_else(|| {
            format!(
                "run-baselines printed no result for {planner} (exit {:?}): {}",
                out.status.code(),
                String::from_utf8_lossy(&out.stderr)
                    .lines()
                    .last()
                    .unwrap_or("")
            )
        })
}
