//! The coordinator's journal in `--state-dir`: one JSON line per event of every job
//! (`jobs.jsonl`), appended and flushed as it happens, so that a restarted coordinator knows
//! which jobs finished (and does not run them again) and what each archived.
//!
//! Lines: `{"job": ID, "event": "submitted" | "plan" | "finished", "unix_ms": T, …}`. A
//! `submitted` line carries the whole job spec (so a restarted coordinator can run a job that
//! did not finish), a `finished` line the job's result, a `plan` line one archived plan (cost,
//! source). A line cut short by a crash is skipped on reading.

use plahx_proto::v1;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

/// A job's outcome as the journal keeps it (the same fields as `v1::JobResult`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JobOutcome {
    pub report_json: String,
    pub error: String,
    pub error_class: String,
}

/// A job spec as the journal keeps it (the fields of `v1::JobSpec`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpecRecord {
    pub domain_name: String,
    pub domain_pddl: String,
    pub problem_name: String,
    pub problem_pddl: String,
    pub planner: String,
    pub config_toml: String,
    pub heuristic: String,
    pub time_limit_s: Option<f64>,
    pub node_limit: Option<u64>,
    pub spread: String,
    #[serde(default)]
    pub no_mutex_pruning: bool,
    #[serde(default)]
    pub memory_limit_mib: Option<u64>,
}

impl From<&v1::JobSpec> for SpecRecord {
    fn from(s: &v1::JobSpec) -> Self {
        SpecRecord {
            domain_name: s.domain_name.clone(),
            domain_pddl: s.domain_pddl.clone(),
            problem_name: s.problem_name.clone(),
            problem_pddl: s.problem_pddl.clone(),
            planner: s.planner.clone(),
            config_toml: s.config_toml.clone(),
            heuristic: s.heuristic.clone(),
            time_limit_s: s.time_limit_s,
            node_limit: s.node_limit,
            spread: s.spread.clone(),
            no_mutex_pruning: s.no_mutex_pruning,
            memory_limit_mib: s.memory_limit_mib,
        }
    }
}

impl From<SpecRecord> for v1::JobSpec {
    fn from(s: SpecRecord) -> Self {
        v1::JobSpec {
            domain_name: s.domain_name,
            domain_pddl: s.domain_pddl,
            problem_name: s.problem_name,
            problem_pddl: s.problem_pddl,
            planner: s.planner,
            config_toml: s.config_toml,
            heuristic: s.heuristic,
            time_limit_s: s.time_limit_s,
            node_limit: s.node_limit,
            spread: s.spread,
            no_mutex_pruning: s.no_mutex_pruning,
            memory_limit_mib: s.memory_limit_mib,
        }
    }
}

#[derive(Serialize, Deserialize)]
struct Line {
    job: String,
    event: String,
    unix_ms: u128,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    outcome: Option<JobOutcome>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    detail: Option<serde_json::Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    spec: Option<SpecRecord>,
}

/// The open journal.
pub struct Journal {
    path: PathBuf,
    file: File,
    finished: BTreeMap<String, JobOutcome>,
    /// Submitted, not finished, in submission order.
    unfinished: Vec<(String, SpecRecord)>,
}

fn now_ms() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis())
        .unwrap_or(0)
}

impl Journal {
    /// Opens (creating) `dir/jobs.jsonl` and reads which jobs finished.
    pub fn open(dir: &Path) -> std::io::Result<Journal> {
        std::fs::create_dir_all(dir)?;
        let path = dir.join("jobs.jsonl");
        let mut finished = BTreeMap::new();
        let mut submitted: Vec<(String, SpecRecord)> = Vec::new();
        if path.exists() {
            for line in BufReader::new(File::open(&path)?).lines() {
                let Ok(line) = line else { break };
                let Ok(l) = serde_json::from_str::<Line>(&line) else {
                    tracing::warn!(file = %path.display(), "skipping a damaged journal line");
                    continue;
                };
                match (l.event.as_str(), l.outcome, l.spec) {
                    ("finished", Some(o), _) => {
                        finished.insert(l.job, o);
                    }
                    ("submitted", _, Some(spec)) => submitted.push((l.job, spec)),
                    _ => {}
                }
            }
        }
        let mut file = OpenOptions::new().create(true).append(true).open(&path)?;
        // A fragment left by a crash must not swallow the next line.
        let ends_cleanly = std::fs::read(&path).map(|b| b.last().is_none_or(|&c| c == b'\n'))?;
        if !ends_cleanly {
            file.write_all(b"\n")?;
        }
        let mut seen = std::collections::BTreeSet::new();
        let unfinished = submitted
            .into_iter()
            .filter(|(job, _)| !finished.contains_key(job) && seen.insert(job.clone()))
            .collect();
        Ok(Journal {
            path,
            file,
            finished,
            unfinished,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The outcome of a job that finished in this or an earlier life of the coordinator.
    pub fn finished(&self, job: &str) -> Option<&JobOutcome> {
        self.finished.get(job)
    }

    /// Jobs submitted in an earlier life that never finished (to be run again), once each.
    pub fn take_unfinished(&mut self) -> Vec<(String, SpecRecord)> {
        std::mem::take(&mut self.unfinished)
    }

    pub fn finished_count(&self) -> usize {
        self.finished.len()
    }

    fn append(&mut self, line: Line, sync: bool) {
        let mut text = serde_json::to_string(&line).expect("journal lines serialise");
        text.push('\n');
        let written = self
            .file
            .write_all(text.as_bytes())
            .and_then(|_| self.file.flush())
            .and_then(|_| if sync { self.file.sync_data() } else { Ok(()) });
        if let Err(e) = written {
            tracing::error!(file = %self.path.display(), "cannot write the journal: {e}");
        }
    }

    pub fn submitted(&mut self, job: &str, spec: SpecRecord) {
        self.append(
            Line {
                job: job.into(),
                event: "submitted".into(),
                unix_ms: now_ms(),
                outcome: None,
                detail: None,
                spec: Some(spec),
            },
            true,
        );
    }

    pub fn plan(&mut self, job: &str, detail: serde_json::Value) {
        self.append(
            Line {
                job: job.into(),
                event: "plan".into(),
                unix_ms: now_ms(),
                outcome: None,
                detail: Some(detail),
                spec: None,
            },
            false,
        );
    }

    pub fn finish(&mut self, job: &str, outcome: JobOutcome) {
        self.append(
            Line {
                job: job.into(),
                event: "finished".into(),
                unix_ms: now_ms(),
                outcome: Some(outcome.clone()),
                detail: None,
                spec: None,
            },
            true,
        );
        self.finished.insert(job.into(), outcome);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(name: &str) -> SpecRecord {
        SpecRecord {
            domain_name: "d.pddl".into(),
            domain_pddl: "(define (domain d))".into(),
            problem_name: name.into(),
            problem_pddl: String::new(),
            planner: "plahx".into(),
            config_toml: String::new(),
            heuristic: "ff".into(),
            time_limit_s: Some(1.5),
            node_limit: None,
            spread: "auto".into(),
            no_mutex_pruning: false,
            memory_limit_mib: None,
        }
    }

    #[test]
    fn finished_jobs_survive_a_restart_and_damage() {
        let dir = tempfile::tempdir().unwrap();
        let outcome = JobOutcome {
            report_json: "{\"status\":\"solved\"}".into(),
            error: String::new(),
            error_class: String::new(),
        };
        {
            let mut j = Journal::open(dir.path()).unwrap();
            j.submitted("a", spec("a"));
            j.submitted("b", spec("b"));
            j.finish("a", outcome.clone());
        }
        // A crash mid-line leaves a fragment.
        let mut f = OpenOptions::new()
            .append(true)
            .open(dir.path().join("jobs.jsonl"))
            .unwrap();
        f.write_all(b"{\"job\":\"b\",\"ev").unwrap();
        let mut j = Journal::open(dir.path()).unwrap();
        j.finish("b", outcome.clone());
        drop(j);
        let j = Journal::open(dir.path()).unwrap();
        assert_eq!(j.finished("a"), Some(&outcome));
        assert_eq!(
            j.finished("b"),
            Some(&outcome),
            "the line after the fragment is intact"
        );
        let j = Journal::open(dir.path()).unwrap();
        assert_eq!(j.finished_count(), 2);
        let mut j = Journal::open(dir.path()).unwrap();
        assert!(j.take_unfinished().is_empty());
        j.submitted("c", spec("c"));
        j.submitted("c", spec("c"));
        assert_eq!(j.finished("c"), None);
        drop(j);
        let mut j = Journal::open(dir.path()).unwrap();
        assert_eq!(
            j.take_unfinished(),
            vec![("c".to_string(), spec("c"))],
            "queued once"
        );
    }
}
