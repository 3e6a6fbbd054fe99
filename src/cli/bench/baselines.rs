//! What every benchmark subcommand shares: finding the benchmark instances (`../shared`),
//! running Fast Downward as the reference planner (found and run as the workers do, its plans
//! checked by our validator), CPU clocks and medians.

use crate::cli::sweep::results::ResultLine;
use crate::cli::sweep::spec::{ProblemSet, Spec};
use crate::cli::sweep::{run_spec, Options, SweepError, Target};
use crate::cli::Exit;
use plahx_core::pddl::SourceFile;
use plahx_core::planner::Status;
use plahx_worker::fast_downward;
pub use plahx_worker::fast_downward::FastDownward;
use serde::Serialize;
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

/// IPC instances named `FOLDER/PROBLEM` (comma-separated; under
/// `benchmarks/ipc/downward-benchmarks`, or `hanoi/…` under
/// `benchmarks/ipc/classical-domains/classical`) as the sweep engine's problem sets, one per
/// instance, in the list's order, grouped as `{group_prefix}FOLDER`.
pub fn ipc_problem_sets(
    list: &str,
    shared: &Path,
    group_prefix: &str,
) -> Result<Vec<ProblemSet>, String> {
    let fd_bench = shared.join("benchmarks/ipc/downward-benchmarks");
    let classical = shared.join("benchmarks/ipc/classical-domains/classical");
    let mut sets = Vec::new();
    for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (folder, problem) = item
            .rsplit_once('/')
            .ok_or_else(|| format!("instance `{item}`: expected FOLDER/PROBLEM"))?;
        let base = if fd_bench.join(folder).is_dir() {
            fd_bench.join(folder)
        } else {
            classical.join(folder)
        };
        let problem = base.join(format!("{}.pddl", problem.trim_end_matches(".pddl")));
        for f in [&base.join("domain.pddl"), &problem] {
            if !f.is_file() {
                return Err(format!("instance `{item}`: no file {}", f.display()));
            }
        }
        sets.push(ProblemSet {
            domain: base.join("domain.pddl"),
            problems: problem.display().to_string(),
            group: Some(format!("{group_prefix}{folder}")),
        });
    }
    Ok(sets)
}

/// Runs a bench's `spec` on a single-machine cluster of `workers` (1: one job at a time, for
/// clean timings) and returns its result lines. `keep`: the sweep directory to keep (a rerun
/// skips finished jobs); without it a scratch directory is used and removed. Errors are
/// printed and returned as the exit code.
pub fn run_bench_spec(
    spec: &Spec,
    keep: Option<&Path>,
    workers: usize,
    fast_downward: Option<PathBuf>,
) -> Result<Vec<ResultLine>, Exit> {
    static SCRATCH: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let scratch = std::env::temp_dir().join(format!(
        "plahx-bench-{}-{}",
        std::process::id(),
        SCRATCH.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    let work = keep.map_or_else(|| scratch.clone(), Path::to_path_buf);
    let options = Options {
        target: Target {
            cluster: None,
            token_file: None,
            workers: Some(workers.max(1)),
            transport: "shm".into(),
            in_flight: Some(workers.max(1)),
        },
        fast_downward,
        shard: None,
        retry_failed: false,
        list: false,
        quiet: false,
    };
    let result = run_spec(spec, Path::new("."), &work, &options);
    let lines = crate::cli::sweep::results::read_all(&work);
    if keep.is_none() {
        let _ = std::fs::remove_dir_all(&scratch);
    }
    let fail = |e: String, exit: Exit| {
        eprintln!("error: {e}");
        exit
    };
    match result {
        Ok(s) if s.interrupted => return Err(Exit::Interrupted),
        Ok(_) => {}
        Err(SweepError::Input(e)) => return Err(fail(e, Exit::InputError)),
        Err(SweepError::Run(e)) => return Err(fail(e, Exit::Failure)),
    }
    lines.map_err(|e| fail(e, Exit::Failure))
}

/// One planner's run of one instance in a bench's tables, from its sweep result line.
#[derive(Serialize, Clone, Debug, Default)]
pub struct Run {
    pub planner: String,
    pub status: String,
    pub length: Option<u64>,
    /// The worker's CPU seconds for the job (Fast Downward: its whole process tree).
    pub cpu_s: Option<f64>,
    pub search_s: Option<f64>,
    pub expanded: Option<u64>,
    pub valid: Option<bool>,
    /// PLAHX only: `population`, `fallback` or `polish`.
    pub source: Option<String>,
    /// PLAHX only: seconds from the run's start to its first archived plan.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_plan_s: Option<f64>,
    /// PLAHX only: LM-cut(s_I), a lower bound on every plan's cost.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower_bound: Option<u64>,
    /// `bench scale --repeat`: the CPU seconds of every pass (`cpu_s` is their median).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub cpu_s_passes: Vec<f64>,
}

impl Run {
    /// `planner`'s run of `instance` (in `group`) among `lines`, or a `missing` one.
    pub fn find(lines: &[ResultLine], group: &str, instance: &str, planner: &str) -> Run {
        lines
            .iter()
            .find(|l| l.group == group && l.instance == instance && l.planner == planner)
            .map_or_else(
                || Run {
                    planner: planner.to_string(),
                    status: "missing".into(),
                    ..Run::default()
                },
                Run::from_line,
            )
    }

    fn from_line(l: &ResultLine) -> Run {
        let solved = l.status == "solved";
        Run {
            planner: l.planner.clone(),
            status: if l.status == "error" {
                format!("error: {}", l.reason.as_deref().unwrap_or(""))
            } else {
                l.status.clone()
            },
            length: l.length.map(|x| x as u64),
            cpu_s: if solved { l.cpu_seconds } else { None },
            search_s: if solved { l.search_seconds } else { None },
            expanded: Some(l.expansions),
            valid: solved.then_some(true),
            source: l.source.clone(),
            first_plan_s: l.first_plan_seconds,
            lower_bound: l.lower_bound,
            cpu_s_passes: Vec::new(),
        }
    }
}

/// One instance's row of a bench table: every planner's run, in the bench's planner order.
#[derive(Serialize, Debug)]
pub struct Row {
    pub group: String,
    pub instance: String,
    pub runs: Vec<Run>,
}

/// The rows of `keys` with the runs of `planners` found in `lines`, each also printed as a
/// JSON line when `json`.
pub fn rows(
    keys: Vec<(String, String)>,
    planners: &[&str],
    lines: &[ResultLine],
    json: bool,
) -> Vec<Row> {
    let rows: Vec<Row> = keys
        .into_iter()
        .map(|(group, instance)| Row {
            runs: planners
                .iter()
                .map(|p| Run::find(lines, &group, &instance, p))
                .collect(),
            group,
            instance,
        })
        .collect();
    if json {
        for row in &rows {
            println!("{}", serde_json::to_string(row).expect("rows serialise"));
        }
    }
    rows
}

/// The (group, instance) keys of a bench's problem sets, in their order (each set is one
/// instance, named by its file stem as the sweep names it).
pub fn instance_keys(sets: &[ProblemSet]) -> Vec<(String, String)> {
    sets.iter()
        .map(|s| {
            let stem = Path::new(&s.problems)
                .file_stem()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default();
            (s.group.clone().unwrap_or_default(), stem)
        })
        .collect()
}

/// Fast Downward for a bench, found as a sweep's workers find it: `--fast-downward PATH`,
/// `$FAST_DOWNWARD`, the `up-fast-downward` package, and this repository's development venv.
pub fn fast_downward(arg: &Option<PathBuf>) -> Result<FastDownward, String> {
    fast_downward::locate(arg.as_deref()).map_err(|e| e.to_string())
}

/// One Fast Downward run of a bench, its plan checked by our validator.
#[derive(Clone, Debug, Default)]
pub struct FdResult {
    /// As `plan --json` names it (`solved`, `unsolvable`, `no_plan`, `limit`, …), or `error`
    /// when Fast Downward could not run.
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
    let solved = report.status == Status::Solved;
    FdResult {
        // The names `plan --json` and the sweep's result lines use.
        status: serde_json::to_value(report.status)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_else(|| "error".into()),
        length: solved.then_some(report.length as u64),
        expanded: Some(report.expanded),
        valid: had_plan.then_some(solved),
        search_s: Some(report.search_seconds),
        cpu_s: Some(outcome.cpu_seconds),
        error: report.reason,
    }
}
