//! The task of the whole-run and simulate sections (`--task`): a bundled example or a pair of
//! PDDL files, parsed once by clap so that both sections read it the same way.

use crate::examples::{self, Example};
use plahx_core::pddl::SourceFile;
use std::fmt;
use std::path::PathBuf;

#[derive(Clone, Debug)]
pub enum BenchTask {
    Example(&'static Example),
    Files { domain: PathBuf, problem: PathBuf },
}

impl BenchTask {
    /// `example:NAME` or `DOMAIN.pddl:PROBLEM.pddl` (existing files).
    pub fn parse(text: &str) -> Result<BenchTask, String> {
        if let Some(name) = text.strip_prefix("example:") {
            return examples::find(name)
                .map(BenchTask::Example)
                .ok_or_else(|| format!("unknown example `{name}` (`plahx plan --example list`)"));
        }
        match text.split_once(':') {
            Some((d, p)) if PathBuf::from(d).is_file() && PathBuf::from(p).is_file() => {
                Ok(BenchTask::Files {
                    domain: d.into(),
                    problem: p.into(),
                })
            }
            _ => Err(format!(
                "`{text}`: expected example:NAME or DOMAIN.pddl:PROBLEM.pddl (existing files)"
            )),
        }
    }

    /// The task as `plahx plan` arguments.
    pub fn plan_args(&self) -> Vec<String> {
        match self {
            BenchTask::Example(e) => vec!["--example".into(), e.name.into()],
            BenchTask::Files { domain, problem } => vec![
                "-d".into(),
                domain.display().to_string(),
                "-p".into(),
                problem.display().to_string(),
            ],
        }
    }

    /// The domain and problem texts.
    pub fn sources(&self) -> Result<(SourceFile, SourceFile), String> {
        match self {
            BenchTask::Example(e) => Ok((
                SourceFile::new("domain.pddl", e.domain),
                SourceFile::new("problem.pddl", e.problem),
            )),
            BenchTask::Files { domain, problem } => {
                let read = |f: &PathBuf| SourceFile::read(f).map_err(|e| e.to_string());
                Ok((read(domain)?, read(problem)?))
            }
        }
    }
}

impl fmt::Display for BenchTask {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BenchTask::Example(e) => write!(f, "example:{}", e.name),
            BenchTask::Files { domain, problem } => {
                write!(f, "{}:{}", domain.display(), problem.display())
            }
        }
    }
}
