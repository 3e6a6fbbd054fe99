//! Fast Downward as a planner of whole jobs (`fd-lama-first`, `fd-astar-lmcut`, …).
//!
//! [`FastDownward`] is how to start the driver on this machine: a command (the driver script
//! or an executable) and the interpreter in front of it, if any. [`locate`] finds it, in this
//! order: an explicit path (`--fast-downward`), `$FAST_DOWNWARD`, the `up-fast-downward`
//! Python package importable by `$PYTHON` or `python3`, and, for this repository's own
//! development only, the venv that `../shared/tools/install-baselines` prepares.
//!
//! [`run`] starts one search in a scratch directory, in its own process group, enforces the
//! time limit (Fast Downward's own limit plus a wall-clock safety net) and Ctrl-C, and reads
//! the plan file back as ground action names; the caller validates them with our validator.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The Fast Downward configurations a job may name, and their driver arguments.
/// `fd-lazy-greedy-ff-pref` is FD's closest relative of FF, the paper's LLM-P-FF.
pub const CONFIGURATIONS: [(&str, &[&str]); 6] = [
    ("fd-lama-first", &["--alias", "lama-first"]),
    ("fd-astar-lmcut", &["--search", "astar(lmcut())"]),
    ("fd-astar-ff", &["--search", "astar(ff())"]),
    ("fd-gbfs-ff", &["--search", "eager_greedy([ff()])"]),
    ("fd-astar-blind", &["--search", "astar(blind())"]),
    (
        "fd-lazy-greedy-ff-pref",
        &["--search", "lazy_greedy([ff()], preferred=[ff()])"],
    ),
];

/// The driver arguments of a configuration, `None` for an unknown name.
pub fn configuration(planner: &str) -> Option<&'static [&'static str]> {
    CONFIGURATIONS
        .iter()
        .find(|(name, _)| *name == planner)
        .map(|(_, args)| *args)
}

/// How to start Fast Downward's driver here.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FastDownward {
    /// The interpreter for a `.py` driver (`None`: the driver is executable itself).
    pub python: Option<PathBuf>,
    pub driver: PathBuf,
    /// Where it was found (for messages): "--fast-downward", "$FAST_DOWNWARD", …
    pub found_by: String,
}

#[derive(Debug, thiserror::Error)]
pub enum LocateError {
    #[error("{0} does not exist")]
    Missing(String),
    #[error(
        "Fast Downward was not found: pass --fast-downward PATH (its fast-downward.py), set \
         $FAST_DOWNWARD, or install the Python package (`pip install up-fast-downward`) for \
         `python3` or $PYTHON"
    )]
    NotFound,
}

impl FastDownward {
    fn from_path(path: &Path, found_by: &str) -> Result<FastDownward, LocateError> {
        if !path.is_file() {
            return Err(LocateError::Missing(format!(
                "{found_by} {}",
                path.display()
            )));
        }
        let python = path
            .extension()
            .is_some_and(|e| e == "py")
            .then(|| PathBuf::from(std::env::var_os("PYTHON").unwrap_or("python3".into())));
        Ok(FastDownward {
            python,
            driver: path.to_path_buf(),
            found_by: found_by.to_string(),
        })
    }

    fn command(&self) -> Command {
        match &self.python {
            Some(py) => {
                let mut c = Command::new(py);
                c.arg(&self.driver);
                c
            }
            None => Command::new(&self.driver),
        }
    }
}

/// Finds Fast Downward (see the module comment for the order).
pub fn locate(explicit: Option<&Path>) -> Result<FastDownward, LocateError> {
    if let Some(p) = explicit {
        return FastDownward::from_path(p, "--fast-downward");
    }
    if let Some(p) = std::env::var_os("FAST_DOWNWARD").filter(|p| !p.is_empty()) {
        return FastDownward::from_path(Path::new(&p), "$FAST_DOWNWARD");
    }
    let python = std::env::var_os("PYTHON").unwrap_or("python3".into());
    if let Some(fd) = from_python_package(Path::new(&python)) {
        return Ok(fd);
    }
    development_fallback().ok_or(LocateError::NotFound)
}

/// The driver inside the `up_fast_downward` package, if `python` can import it.
fn from_python_package(python: &Path) -> Option<FastDownward> {
    let out = Command::new(python)
        .args([
            "-c",
            "import os, up_fast_downward as m; \
             print(os.path.join(os.path.dirname(m.__file__), 'downward', 'fast-downward.py'))",
        ])
        .stderr(Stdio::null())
        .output()
        .ok()?;
    let driver = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    (out.status.success() && driver.is_file()).then(|| FastDownward {
        python: Some(python.to_path_buf()),
        driver,
        found_by: format!("the up-fast-downward package of {}", python.display()),
    })
}

/// This repository's reference tools beside it (never on a user's machine): the venv that
/// `shared/tools/install-baselines` creates holds `up-fast-downward`.
fn development_fallback() -> Option<FastDownward> {
    let installer =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/tools/install-baselines");
    if !installer.is_file() {
        return None;
    }
    let out = Command::new(&installer)
        .stderr(Stdio::null())
        .output()
        .ok()?;
    let venv = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let mut fd = from_python_package(&Path::new(&venv).join("bin/python"))?;
    fd.found_by = format!("the development venv {venv}");
    Some(fd)
}

/// How a Fast Downward run ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Ending {
    /// A plan file was written (names still to be validated).
    Plan(Vec<String>),
    /// Proved unsolvable (exit codes 10, 11).
    Unsolvable,
    /// Incomplete search without a plan (exit code 12).
    NoPlan,
    /// Time limit (its own, exit 23, or our safety net).
    TimeLimit,
    /// Memory limit (exit 22).
    MemoryLimit,
    Cancelled,
    /// Anything else: the exit code and the log's last lines.
    Failed(String),
}

/// One Fast Downward search's outcome.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub ending: Ending,
    pub expanded: u64,
    pub generated: u64,
    pub search_seconds: f64,
    pub wall_seconds: f64,
    /// CPU seconds of the driver and everything it ran (translator, search), from the
    /// driver's own rusage: exact even when other threads of this process run searches too.
    pub cpu_seconds: f64,
}

/// Runs configuration `planner` on the task's texts; `time_limit` in seconds.
pub fn run(
    fd: &FastDownward,
    planner: &str,
    domain_pddl: &str,
    problem_pddl: &str,
    time_limit: Option<f64>,
    cancel: &AtomicBool,
) -> Result<Outcome, String> {
    let args = configuration(planner).ok_or_else(|| format!("unknown planner `{planner}`"))?;
    let dir = std::env::temp_dir().join(format!(
        "plahx-fd-{}-{}",
        std::process::id(),
        SCRATCH.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let result = run_in(
        fd,
        args,
        &dir,
        domain_pddl,
        problem_pddl,
        time_limit,
        cancel,
    );
    let _ = std::fs::remove_dir_all(&dir);
    result
}

static SCRATCH: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

fn run_in(
    fd: &FastDownward,
    args: &[&str],
    dir: &Path,
    domain_pddl: &str,
    problem_pddl: &str,
    time_limit: Option<f64>,
    cancel: &AtomicBool,
) -> Result<Outcome, String> {
    use std::os::unix::process::CommandExt;
    let io = |e: std::io::Error| format!("Fast Downward's scratch directory: {e}");
    std::fs::write(dir.join("domain.pddl"), domain_pddl).map_err(io)?;
    std::fs::write(dir.join("problem.pddl"), problem_pddl).map_err(io)?;
    let log = std::fs::File::create(dir.join("log.txt")).map_err(io)?;
    let mut cmd = fd.command();
    if let Some(t) = time_limit {
        cmd.args([
            "--overall-time-limit",
            &format!("{}s", t.ceil().max(1.0) as u64),
        ]);
    }
    cmd.args(["--plan-file", "plan.txt", "--sas-file", "output.sas"])
        .args(args.iter().take_while(|a| **a != "--search"))
        .args(["domain.pddl", "problem.pddl"])
        .args(args.iter().skip_while(|a| **a != "--search"))
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(log.try_clone().map_err(io)?)
        .stderr(log)
        .process_group(0);
    let started = Instant::now();
    let child = cmd
        .spawn()
        .map_err(|e| format!("cannot start Fast Downward ({}): {e}", fd.driver.display()))?;
    let pid = child.id() as libc::pid_t;
    // Its own limit counts CPU time; ours is the wall-clock net under it.
    let net = time_limit.map(|t| Duration::from_secs_f64(2.0 * t + 10.0));
    let mut stopped = None;
    let (code, cpu_seconds) = loop {
        if let Some(ended) = reap(pid, false)? {
            break ended;
        }
        let why = if cancel.load(Ordering::Relaxed) {
            Some(Ending::Cancelled)
        } else if net.is_some_and(|n| started.elapsed() > n) {
            Some(Ending::TimeLimit)
        } else {
            None
        };
        if let Some(why) = why {
            // SAFETY: a negative pid names the child's own process group.
            unsafe {
                libc::kill(-pid, libc::SIGKILL);
            }
            stopped = Some(why);
            break reap(pid, true)?.unwrap_or((None, 0.0));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let text = std::fs::read_to_string(dir.join("log.txt")).unwrap_or_default();
    let ending = match (stopped, code) {
        (Some(e), _) => e,
        (None, Some(0..=3)) => match read_plan(&dir.join("plan.txt")) {
            Some(plan) => Ending::Plan(plan),
            None => Ending::Failed("exit 0 without a plan file".into()),
        },
        (None, Some(10 | 11)) => Ending::Unsolvable,
        (None, Some(12)) => Ending::NoPlan,
        (None, Some(20 | 22)) => Ending::MemoryLimit,
        (None, Some(21 | 23 | 24)) => Ending::TimeLimit,
        (None, code) => Ending::Failed(format!(
            "Fast Downward exited with {code:?}: {}",
            text.lines().rev().take(3).collect::<Vec<_>>().join(" | ")
        )),
    };
    Ok(Outcome {
        ending,
        expanded: last_number(&text, "] Expanded ").unwrap_or(0.0) as u64,
        generated: last_number(&text, "] Generated ").unwrap_or(0.0) as u64,
        search_seconds: last_number(&text, "] Search time: ").unwrap_or(0.0),
        wall_seconds: started.elapsed().as_secs_f64(),
        cpu_seconds,
    })
}

/// Reaps `pid` once it ended (waiting for it when `block`): its exit code (`None` after a
/// signal) and the CPU seconds of it and the children it reaped. `wait4` instead of
/// `Child::try_wait`, because only it returns the child's own rusage.
fn reap(pid: libc::pid_t, block: bool) -> Result<Option<(Option<i32>, f64)>, String> {
    let mut status = 0;
    // SAFETY: wait4 writes only into the status and the zeroed rusage we pass.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let flags = if block { 0 } else { libc::WNOHANG };
    let got = unsafe { libc::wait4(pid, &mut status, flags, &mut usage) };
    if got == 0 {
        return Ok(None);
    }
    if got < 0 {
        return Err(format!(
            "waiting for Fast Downward: {}",
            std::io::Error::last_os_error()
        ));
    }
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    let code = libc::WIFEXITED(status).then(|| libc::WEXITSTATUS(status));
    Ok(Some((code, t(usage.ru_utime) + t(usage.ru_stime))))
}

/// The ground action names of an IPC plan file (comments after `;` dropped).
pub fn read_plan(path: &Path) -> Option<Vec<String>> {
    let text = std::fs::read_to_string(path).ok()?;
    Some(
        text.lines()
            .map(|l| l.split(';').next().unwrap_or("").trim())
            .filter(|l| !l.is_empty())
            .map(str::to_string)
            .collect(),
    )
}

/// The number right after the last occurrence of `marker` in the log that has one (FD's
/// "Expanded until last jump: N" follows its "Expanded N").
fn last_number(log: &str, marker: &str) -> Option<f64> {
    log.rmatch_indices(marker).find_map(|(at, _)| {
        let digits: String = log[at + marker.len()..]
            .chars()
            .take_while(|c| c.is_ascii_digit() || *c == '.')
            .collect();
        digits.trim_end_matches('.').parse().ok()
    })
}

/// CPU seconds of this process and its reaped children (Fast Downward's driver reaps its
/// translator and search, so their time is in it once the driver is reaped).
pub fn cpu_seconds_with_children() -> f64 {
    let get = |who| {
        // SAFETY: getrusage writes into the zeroed struct we pass.
        unsafe {
            let mut u: libc::rusage = std::mem::zeroed();
            libc::getrusage(who, &mut u);
            let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
            t(u.ru_utime) + t(u.ru_stime)
        }
    };
    get(libc::RUSAGE_SELF) + get(libc::RUSAGE_CHILDREN)
}

/// A whole job with a Fast Downward planner: the search runs here, its plan is validated on
/// our reading of the task, and the report is the JSON of `PlanReport` (plus `"fd"`, where
/// the driver was found).
pub fn run_job(spec: &plahx_proto::v1::JobSpec, cancel: &AtomicBool) -> Result<String, String> {
    use plahx_core::pddl::SourceFile;
    let d = SourceFile::new(spec.domain_name.clone(), spec.domain_pddl.clone());
    let p = SourceFile::new(spec.problem_name.clone(), spec.problem_pddl.clone());
    let fd = locate(None).map_err(|e| e.to_string())?;
    let (report, _) = solve(&fd, &spec.planner, &d, &p, spec.time_limit_s, cancel)?;
    let mut v = serde_json::to_value(&report).map_err(|e| e.to_string())?;
    v["fd"] = serde_json::json!({ "driver": fd.driver, "found_by": fd.found_by });
    serde_json::to_string(&v).map_err(|e| e.to_string())
}

/// Runs configuration `planner` on the task and checks its plan with our validator: a
/// `PlanReport` whose plan, when `Solved`, passed it, and the run's [`Outcome`] (CPU time).
pub fn solve(
    fd: &FastDownward,
    planner: &str,
    domain: &plahx_core::pddl::SourceFile,
    problem: &plahx_core::pddl::SourceFile,
    time_limit: Option<f64>,
    cancel: &AtomicBool,
) -> Result<(plahx_core::planner::PlanReport, Outcome), String> {
    use plahx_core::planner::{accept_plan, PlanReport, Status};
    use plahx_core::search::{LimitKind, SearchStats};
    let started = Instant::now();
    let (lifted, _) = plahx_core::pddl::parse_task(domain, problem).map_err(|e| e.to_string())?;
    let out = run(
        fd,
        planner,
        domain.text(),
        problem.text(),
        time_limit,
        cancel,
    )?;
    let mut report = PlanReport {
        status: Status::NoPlan,
        plan: Vec::new(),
        length: 0,
        cost: 0,
        limit: None,
        expanded: out.expanded,
        generated: out.generated,
        evaluated: 0,
        ground_actions: 0,
        ground_facts: 0,
        grounding_seconds: 0.0,
        search_seconds: out.search_seconds,
        total_seconds: 0.0,
        reason: None,
        search: SearchStats::default(),
        plahx: None,
    };
    match out.ending.clone() {
        Ending::Plan(names) => accept_plan(&lifted, names, &mut report),
        Ending::Unsolvable => report.status = Status::Unsolvable,
        Ending::NoPlan => {}
        Ending::TimeLimit => {
            report.status = Status::Limit;
            report.limit = Some(LimitKind::Time);
        }
        Ending::MemoryLimit => {
            report.status = Status::Limit;
            report.limit = Some(LimitKind::Memory);
        }
        Ending::Cancelled => report.status = Status::Cancelled,
        Ending::Failed(why) => {
            report.status = Status::InternalError;
            report.reason = Some(why);
        }
    }
    report.total_seconds = started.elapsed().as_secs_f64();
    Ok((report, out))
}

/// Fast Downward's translator alone (`--translate`) on the two files: its operator count.
pub fn translator_operators(
    fd: &FastDownward,
    domain: &Path,
    problem: &Path,
    work: &Path,
) -> Result<usize, String> {
    std::fs::create_dir_all(work).map_err(|e| format!("{}: {e}", work.display()))?;
    // The translator runs in `work` (it writes output.sas there): paths must not be relative.
    let absolute = |p: &Path| std::path::absolute(p).map_err(|e| format!("{}: {e}", p.display()));
    let out = fd
        .command()
        .arg("--translate")
        .arg(absolute(domain)?)
        .arg(absolute(problem)?)
        .current_dir(work)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("cannot run {}: {e}", fd.driver.display()))?;
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .find_map(|l| l.strip_prefix("Translator operators: "))
        .and_then(|n| n.trim().parse().ok())
        .ok_or_else(|| {
            format!(
                "the translator printed no operator count for {} (exit {:?})",
                problem.display(),
                out.status.code()
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_files_read_without_comments() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("plan.txt");
        std::fs::write(&p, "(pick-up a)\n(stack a b)\n; cost = 2 (unit cost)\n").unwrap();
        assert_eq!(
            read_plan(&p).unwrap(),
            vec!["(pick-up a)".to_string(), "(stack a b)".to_string()]
        );
    }

    #[test]
    fn log_numbers_are_the_last_ones() {
        let log = "[t=0.1s] Expanded 3 state(s).\n[t=0.2s] Expanded 17 state(s).\n\
                   [t=0.2s] Expanded until last jump: 12 state(s).\n\
                   [t=0.2s] Search time: 0.05s\n";
        assert_eq!(last_number(log, "] Expanded "), Some(17.0));
        assert_eq!(last_number(log, "] Search time: "), Some(0.05));
        assert_eq!(last_number(log, "] Generated "), None);
    }

    #[test]
    fn an_explicit_path_that_is_missing_is_named() {
        let e = locate(Some(Path::new("/nonexistent/fast-downward.py"))).unwrap_err();
        assert!(
            e.to_string().contains("/nonexistent/fast-downward.py"),
            "{e}"
        );
    }

    #[test]
    fn configurations_are_known_by_name() {
        assert!(configuration("fd-lama-first").is_some());
        assert!(configuration("lama").is_none());
    }
}
