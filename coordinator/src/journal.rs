//! The coordinator's journal in `--state-dir`: one JSON line per event of every job
//! (`jobs.jsonl`), appended and flushed as it happens, so that a restarted coordinator knows
//! which jobs finished (and does not run them again) and what each archived.
//!
//! Lines: `{"job": ID, "event": "submitted" | "plan" | "finished", "unix_ms": T, …}`. A
//! `finished` line carries the job's result; a `plan` line one archived plan (cost, source).
//! A line cut short by a crash is skipped on reading.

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

#[derive(Serialize, Deserialize)]
struct Line {
    job: String,
    event: String,
    unix_ms: u128,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    outcome: Option<JobOutcome>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    detail: Option<serde_json::Value>,
}

/// The open journal.
pub struct Journal {
    path: PathBuf,
    file: File,
    finished: BTreeMap<String, JobOutcome>,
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
        if path.exists() {
            for line in BufReader::new(File::open(&path)?).lines() {
                let Ok(line) = line else { break };
                let Ok(l) = serde_json::from_str::<Line>(&line) else {
                    tracing::warn!(file = %path.display(), "skipping a damaged journal line");
                    continue;
                };
                if l.event == "finished" {
                    if let Some(o) = l.outcome {
                        finished.insert(l.job, o);
                    }
                }
            }
        }
        let mut file = OpenOptions::new().create(true).append(true).open(&path)?;
        // A fragment left by a crash must not swallow the next line.
        let ends_cleanly = std::fs::read(&path).map(|b| b.last().is_none_or(|&c| c == b'\n'))?;
        if !ends_cleanly {
            file.write_all(b"\n")?;
        }
        Ok(Journal {
            path,
            file,
            finished,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The outcome of a job that finished in this or an earlier life of the coordinator.
    pub fn finished(&self, job: &str) -> Option<&JobOutcome> {
        self.finished.get(job)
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

    pub fn submitted(&mut self, job: &str, detail: serde_json::Value) {
        self.append(
            Line {
                job: job.into(),
                event: "submitted".into(),
                unix_ms: now_ms(),
                outcome: None,
                detail: Some(detail),
            },
            false,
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
            },
            true,
        );
        self.finished.insert(job.into(), outcome);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
            j.submitted("a", serde_json::json!({"planner": "plahx"}));
            j.submitted("b", serde_json::json!({}));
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
        j.submitted("c", serde_json::json!({}));
        assert_eq!(j.finished("c"), None);
    }
}
