//! `DIR/results.jsonl`: one [`ResultLine`] per finished job, appended and flushed as each
//! finishes, so a killed sweep loses at most the jobs that were running. A rerun reads every
//! `results*.jsonl` of the directory (shards of a job array write `results.K-of-N.jsonl`) to
//! know which jobs are done; a torn last line (the process died mid-write) is ignored.

use super::spec::{Instance, Job};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashSet};
use std::io::Write;
use std::path::{Path, PathBuf};

/// One finished job.
#[derive(Serialize, Deserialize, Clone, Debug, Default)]
pub struct ResultLine {
    /// The job's stable id (see `spec::job_id`).
    pub job: String,
    pub group: String,
    pub instance: String,
    pub planner: String,
    /// The grid cell (plahx) or the heuristic (astar/gbfs).
    pub params: BTreeMap<String, serde_json::Value>,
    pub seed: Option<u64>,
    pub time_limit: f64,
    /// solved, unsolvable, no_plan, limit, cancelled, internal_error, or error (the job
    /// could not run; `reason` says why, `error_class` is input, resource or internal).
    pub status: String,
    pub reason: Option<String>,
    pub error_class: Option<String>,
    pub length: Option<usize>,
    pub cost: Option<u64>,
    pub expansions: u64,
    /// Wall seconds of the job where it ran (parsing to validated plan).
    pub seconds: f64,
    /// Seconds of the search alone (grounding excluded; Fast Downward: its "Search time").
    pub search_seconds: Option<f64>,
    /// CPU seconds of the worker process (and its children: Fast Downward) for the job.
    pub cpu_seconds: Option<f64>,
    /// Where the plan came from: population, fallback, polish (plahx), search (astar,
    /// gbfs), fast-downward.
    pub source: Option<String>,
    /// Worker names that ran the job.
    pub worker: Option<String>,
    /// |A|, and the population search's metrics (plahx).
    pub ground_actions: Option<usize>,
    pub population: Option<usize>,
    pub islands: Option<usize>,
    pub max_genome_length: Option<usize>,
    pub subspace_max: Option<usize>,
    pub effective_space_mean: Option<f64>,
    pub pscr: Option<f64>,
    pub generations: Option<usize>,
    /// plahx: wall seconds from the run's start to its first archived plan.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_plan_seconds: Option<f64>,
    /// plahx: LM-cut(s_I), a lower bound on every plan's cost (when computed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower_bound: Option<u64>,
    /// Unix seconds when the job's result arrived.
    pub finished_at: f64,
}

impl ResultLine {
    /// The line of a job that ran: `report` is the coordinator's JSON (PlanReport plus
    /// `cluster`).
    pub fn from_report(
        job: &Job,
        inst: &Instance,
        time_limit: f64,
        report: &serde_json::Value,
    ) -> ResultLine {
        let mut line = Self::base(job, inst, time_limit);
        let s = |k: &str| report[k].as_str().map(str::to_string);
        let u = |v: &serde_json::Value| v.as_u64().map(|x| x as usize);
        line.status = s("status").unwrap_or_else(|| "internal_error".into());
        line.reason = s("reason");
        let solved = line.status == "solved";
        line.length = solved.then(|| u(&report["length"])).flatten();
        line.cost = solved.then(|| report["cost"].as_u64()).flatten();
        line.expansions = report["expanded"].as_u64().unwrap_or(0);
        line.seconds = report["total_seconds"].as_f64().unwrap_or(0.0);
        line.search_seconds = report["search_seconds"].as_f64();
        line.ground_actions = u(&report["ground_actions"]).filter(|&a| a > 0);
        let cluster = &report["cluster"];
        line.worker = cluster["transport"]
            .as_object()
            .map(|m| m.keys().cloned().collect::<Vec<_>>().join(","));
        let plahx = &report["plahx"];
        line.cpu_seconds = cpu_seconds(report);
        if plahx.is_object() {
            line.population = u(&plahx["population"]);
            line.islands = u(&plahx["islands"]);
            line.max_genome_length = u(&plahx["max_genome_length"]);
            line.subspace_max = u(&plahx["subspace_max"]);
            line.effective_space_mean = plahx["effective_space_mean"].as_f64();
            line.pscr = plahx["pscr"].as_f64();
            line.generations = u(&plahx["generations"]);
            line.first_plan_seconds = plahx["archive"].as_array().and_then(|a| {
                a.iter()
                    .filter_map(|p| p["seconds"].as_f64())
                    .reduce(f64::min)
            });
            line.lower_bound = plahx["lower_bound"].as_u64();
        }
        line.source = solved
            .then(|| match job.planner.as_str() {
                "plahx" => plahx_source(&plahx["source"]),
                "astar" | "gbfs" => Some("search".into()),
                _ => Some("fast-downward".into()),
            })
            .flatten();
        line
    }

    /// The line of a job that could not run.
    pub fn from_error(
        job: &Job,
        inst: &Instance,
        time_limit: f64,
        class: &str,
        reason: String,
    ) -> ResultLine {
        let mut line = Self::base(job, inst, time_limit);
        line.status = "error".into();
        line.error_class = Some(class.to_string());
        line.reason = Some(reason);
        line
    }

    fn base(job: &Job, inst: &Instance, time_limit: f64) -> ResultLine {
        ResultLine {
            job: job.id.clone(),
            group: inst.group.clone(),
            instance: inst.name.clone(),
            planner: job.planner.clone(),
            params: job.params.clone(),
            seed: job.seed,
            time_limit,
            finished_at: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64()),
            ..ResultLine::default()
        }
    }

    /// Whether a rerun leaves this job alone: everything except cancelled jobs and jobs the
    /// cluster could not run (resource errors: a lost coordinator, no workers).
    pub fn is_final(&self) -> bool {
        self.status != "cancelled" && self.error_class.as_deref() != Some("resource")
    }
}

/// `PlanSource` is tagged by `kind` (`{"kind": "population", "island": …}`).
fn plahx_source(v: &serde_json::Value) -> Option<String> {
    v["kind"].as_str().map(str::to_string)
}

/// Every results file of a sweep directory.
pub fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("results") && n.ends_with(".jsonl"))
        })
        .collect();
    out.sort();
    out
}

/// Every readable line of the sweep directory's results files; `Err` names a malformed line
/// that is not the last of its file.
pub fn read_all(dir: &Path) -> Result<Vec<ResultLine>, String> {
    let mut out = Vec::new();
    for f in files(dir) {
        let text =
            std::fs::read_to_string(&f).map_err(|e| format!("cannot read {}: {e}", f.display()))?;
        let lines: Vec<&str> = text.lines().collect();
        for (n, l) in lines.iter().enumerate() {
            if l.trim().is_empty() {
                continue;
            }
            match serde_json::from_str::<ResultLine>(l) {
                Ok(r) => out.push(r),
                // A torn last line: the writer died mid-line; that job runs again.
                Err(_) if n + 1 == lines.len() && !text.ends_with('\n') => {}
                Err(e) => return Err(format!("{}:{}: {e}", f.display(), n + 1)),
            }
        }
    }
    Ok(out)
}

/// Each job's result: its last final line, in the order jobs first appear. A rerun's line
/// supersedes an earlier one, and lines of runs that did not happen (cancelled, or the cluster
/// could not run the job) are not results.
pub fn per_job(lines: Vec<ResultLine>) -> Vec<ResultLine> {
    let mut order: Vec<String> = Vec::new();
    let mut last: std::collections::HashMap<String, ResultLine> = std::collections::HashMap::new();
    for line in lines.into_iter().filter(ResultLine::is_final) {
        if !last.contains_key(&line.job) {
            order.push(line.job.clone());
        }
        last.insert(line.job.clone(), line);
    }
    order
        .into_iter()
        .filter_map(|job| last.remove(&job))
        .collect()
}

/// The ids of the jobs a rerun skips.
pub fn finished(dir: &Path) -> Result<HashSet<String>, String> {
    Ok(read_all(dir)?
        .into_iter()
        .filter(ResultLine::is_final)
        .map(|r| r.job)
        .collect())
}

/// The results file, opened for appending.
pub struct Writer {
    file: std::fs::File,
    path: PathBuf,
}

impl Writer {
    pub fn open(path: &Path) -> Result<Writer, String> {
        let err = |e: std::io::Error| format!("cannot open {}: {e}", path.display());
        // A torn last line (a killed run) would glue onto the next one: cut it off; its job
        // was not counted as finished and runs again.
        if let Ok(bytes) = std::fs::read(path) {
            if !bytes.is_empty() && bytes.last() != Some(&b'\n') {
                let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
                let f = std::fs::OpenOptions::new()
                    .write(true)
                    .open(path)
                    .map_err(err)?;
                f.set_len(keep as u64).map_err(err)?;
            }
        }
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(err)?;
        Ok(Writer {
            file,
            path: path.to_path_buf(),
        })
    }

    /// Appends one line and flushes it to the file system.
    pub fn append(&mut self, line: &ResultLine) -> Result<(), String> {
        let mut text = serde_json::to_string(line).expect("result lines serialise");
        text.push('\n');
        self.file
            .write_all(text.as_bytes())
            .and_then(|()| self.file.sync_data())
            .map_err(|e| format!("cannot write {}: {e}", self.path.display()))
    }
}

/// A job's CPU seconds from its report: a whole job's are the worker's (Fast Downward's
/// children included) or, for plahx, its driver's process time there; a spread job's are the
/// coordinator's driver plus the seconds every worker reported busy on it (islands and
/// borrowed searches).
fn cpu_seconds(report: &serde_json::Value) -> Option<f64> {
    let cluster = &report["cluster"];
    let plahx = &report["plahx"];
    let busy = cluster["worker_busy_seconds"].as_f64();
    if cluster["workers_with_islands"]
        .as_u64()
        .is_some_and(|n| n > 0)
    {
        return Some(plahx["cpu_seconds"].as_f64().unwrap_or(0.0) + busy.unwrap_or(0.0));
    }
    busy.filter(|&c| c > 0.0 && cluster["workers"].as_u64() == Some(1) && plahx.is_null())
        .or_else(|| plahx["cpu_seconds"].as_f64())
        .or(busy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spread_jobs_cpu_seconds_count_its_workers() {
        let whole_fd = serde_json::json!({"cluster": {"workers": 1, "worker_busy_seconds": 2.5}});
        assert_eq!(cpu_seconds(&whole_fd), Some(2.5));
        let whole_plahx = serde_json::json!({
            "cluster": {"workers": 1, "worker_busy_seconds": 0.0},
            "plahx": {"cpu_seconds": 1.5}
        });
        assert_eq!(cpu_seconds(&whole_plahx), Some(1.5));
        let spread = serde_json::json!({
            "cluster": {"workers": 2, "workers_with_islands": 1, "worker_busy_seconds": 3.0},
            "plahx": {"cpu_seconds": 0.25}
        });
        assert_eq!(cpu_seconds(&spread), Some(3.25));
    }

    fn line(job: &str, status: &str, class: Option<&str>, length: usize) -> ResultLine {
        ResultLine {
            job: job.into(),
            status: status.into(),
            error_class: class.map(str::to_string),
            length: Some(length),
            ..ResultLine::default()
        }
    }

    #[test]
    fn per_job_keeps_each_jobs_last_final_line() {
        let lines = vec![
            line("a", "solved", None, 1),
            line("b", "error", Some("resource"), 0),
            line("c", "cancelled", None, 0),
            line("b", "solved", None, 7),
            line("a", "solved", None, 2),
        ];
        let kept: Vec<(String, Option<usize>)> = per_job(lines)
            .into_iter()
            .map(|l| (l.job, l.length))
            .collect();
        assert_eq!(
            kept,
            vec![("a".to_string(), Some(2)), ("b".to_string(), Some(7))]
        );
    }
}
