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

/// Where Fast Downward is, found by [`locate_fast_downward`].
#[derive(Clone, Debug)]
pub enum FastDownward {
    /// A driver run as `PROGRAM [ARGS…] fast-downward-args` (a `fast-downward.py` under a
    /// Python, or an executable).
    Driver {
        /// The program and its leading arguments.
        command: Vec<String>,
        /// Where it was found, for reports.
        origin: String,
    },
    /// The development fallback: `../shared/tools/run-baselines`.
    Runner(PathBuf),
}

impl std::fmt::Display for FastDownward {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FastDownward::Driver { command, origin } => {
                write!(f, "{} ({origin})", command.join(" "))
            }
            FastDownward::Runner(d) => write!(
                f,
                "{}/tools/run-baselines (development fallback)",
                d.display()
            ),
        }
    }
}

/// `fast-downward.py` inside the `up_fast_downward` package importable by `python`.
fn fd_in_python(python: &str) -> Option<Vec<String>> {
    let out = Command::new(python)
        .args([
            "-c",
            "import os, up_fast_downward as m; print(os.path.join(os.path.dirname(m.__file__), 'downward', 'fast-downward.py'))",
        ])
        .output()
        .ok()?;
    let script = String::from_utf8_lossy(&out.stdout).trim().to_string();
    (out.status.success() && Path::new(&script).is_file()).then(|| vec![python.to_string(), script])
}

fn driver_command(path: &Path) -> Vec<String> {
    let p = path.display().to_string();
    if path.extension().is_some_and(|e| e == "py") {
        vec!["python3".into(), p]
    } else {
        vec![p]
    }
}

/// Finds Fast Downward: `--fast-downward PATH`, `$FAST_DOWNWARD`, the `up-fast-downward`
/// package (importable by `python3`, or in the venv `~/.cache/plahx-baselines/venv`), and only
/// as this repository's development fallback `../shared/tools/run-baselines`.
pub fn locate_fast_downward(
    arg: &Option<PathBuf>,
    shared: &Option<PathBuf>,
) -> Result<FastDownward, String> {
    if let Some(p) = arg {
        return if p.is_file() {
            Ok(FastDownward::Driver {
                command: driver_command(p),
                origin: "--fast-downward".into(),
            })
        } else {
            Err(format!("--fast-downward {}: no such file", p.display()))
        };
    }
    if let Some(p) = std::env::var_os("FAST_DOWNWARD").map(PathBuf::from) {
        if p.is_file() {
            return Ok(FastDownward::Driver {
                command: driver_command(&p),
                origin: "$FAST_DOWNWARD".into(),
            });
        }
        tracing::warn!(
            "$FAST_DOWNWARD={} is not a file; looking further",
            p.display()
        );
    }
    if let Some(command) = fd_in_python("python3") {
        return Ok(FastDownward::Driver {
            command,
            origin: "up-fast-downward (python3)".into(),
        });
    }
    if let Some(home) = std::env::var_os("HOME") {
        let py = PathBuf::from(home).join(".cache/plahx-baselines/venv/bin/python");
        if py.is_file() {
            if let Some(command) = fd_in_python(&py.display().to_string()) {
                return Ok(FastDownward::Driver {
                    command,
                    origin: "up-fast-downward (~/.cache/plahx-baselines/venv)".into(),
                });
            }
        }
    }
    shared_dir(shared).map(FastDownward::Runner).map_err(|_| {
        "Fast Downward was not found: pass --fast-downward PATH (fast-downward.py or an \
         executable), set $FAST_DOWNWARD, or `python3 -m pip install up-fast-downward`"
            .to_string()
    })
}

/// A Fast Downward configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FdConfig {
    /// `--alias lama-first` (LLM-P-FD, ISR-LLM).
    LamaFirst,
    /// `lazy_greedy([ff()], preferred=[ff()])`: FD's closest relative of FF (LLM-P-FF).
    LazyGreedyFfPreferred,
}

impl FdConfig {
    fn runner_name(self) -> &'static str {
        match self {
            FdConfig::LamaFirst => "fd-lama-first",
            FdConfig::LazyGreedyFfPreferred => "fd-lazy-greedy-ff-pref",
        }
    }
}

/// A Fast Downward run: the plan's action names when it found one.
#[derive(Clone, Debug)]
pub struct FdRun {
    /// The plan, `(name arg …)` per step.
    pub plan: Option<Vec<String>>,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// What FD said when it found nothing.
    pub status: String,
}

/// Reads an IPC plan file: one `(action …)` per line, `;` comments skipped.
fn read_plan_file(path: &Path) -> Option<Vec<String>> {
    let text = std::fs::read_to_string(path).ok()?;
    Some(
        text.lines()
            .map(str::trim)
            .filter(|l| l.starts_with('('))
            .map(|l| l.to_ascii_lowercase())
            .collect(),
    )
}

/// Runs Fast Downward on a domain and problem file in `work` (a fresh directory), killed at
/// `timeout` seconds of wall clock.
pub fn run_fast_downward(
    fd: &FastDownward,
    config: FdConfig,
    domain: &Path,
    problem: &Path,
    work: &Path,
    timeout: f64,
) -> Result<FdRun, String> {
    let started = std::time::Instant::now();
    match fd {
        FastDownward::Runner(shared) => {
            let v = run_baseline(shared, config.runner_name(), domain, problem, work, timeout)?;
            let plan = v["plan_file"]
                .as_str()
                .and_then(|p| read_plan_file(Path::new(p)))
                .filter(|_| v["status"] == "solved");
            Ok(FdRun {
                plan,
                seconds: started.elapsed().as_secs_f64(),
                status: v["status"].as_str().unwrap_or("error").to_string(),
            })
        }
        FastDownward::Driver { command, .. } => {
            let plan_file = work.join("plan.txt");
            let mut cmd = Command::new(&command[0]);
            cmd.args(&command[1..])
                .arg("--overall-time-limit")
                .arg(format!("{}s", timeout.ceil() as u64))
                .arg("--plan-file")
                .arg(&plan_file)
                .arg("--sas-file")
                .arg(work.join("output.sas"));
            if config == FdConfig::LamaFirst {
                cmd.args(["--alias", "lama-first"]);
            }
            cmd.arg(domain).arg(problem);
            if config == FdConfig::LazyGreedyFfPreferred {
                cmd.args(["--search", "lazy_greedy([ff()], preferred=[ff()])"]);
            }
            cmd.current_dir(work)
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null());
            let mut child = cmd
                .spawn()
                .map_err(|e| format!("cannot run {}: {e}", command.join(" ")))?;
            let deadline = started + std::time::Duration::from_secs_f64(timeout + 10.0);
            let status = loop {
                if let Some(s) = child.try_wait().map_err(|e| e.to_string())? {
                    break Some(s);
                }
                if std::time::Instant::now() > deadline {
                    let _ = child.kill();
                    let _ = child.wait();
                    break None;
                }
                std::thread::sleep(std::time::Duration::from_millis(20));
            };
            let plan = read_plan_file(&plan_file);
            Ok(FdRun {
                seconds: started.elapsed().as_secs_f64(),
                status: match status {
                    None => "timeout".into(),
                    Some(s) if plan.is_some() => format!("solved (exit {:?})", s.code()),
                    Some(s) => format!("no plan (exit {:?})", s.code()),
                },
                plan,
            })
        }
    }
}
