//! The demonstrations (u_i, z_i) of the prompt 𝒫 = [u₁, z₁, …, u_k, z_k, u_query].
//!
//! They come from a *train split* that never overlaps the evaluated instances:
//!
//! - for the benchmark's four domains, the generator's candidates under [`TRAIN_SEED`] (the
//!   evaluated benchmark is generated under another seed, 0 by default), skipping every task
//!   whose Z equals one in the caller's exclusion set (the evaluated instances) — so even a
//!   coincidental repeat of an evaluated task is never shown;
//! - for any other domain, a directory in the format of `plahx bench generate` (`index.jsonl`
//!   with `task_file`, `abstraction` and `problem` paths), given with `--examples DIR`.
//!
//! Each [`Demonstration`] keeps its PDDL problem too, which the LLM+P-style baselines show
//! instead of Z.

use crate::error::TranslateError;
use crate::target::TargetDomain;
use plahx_domains::generate::candidate;
use serde_json::Value;
use std::collections::HashSet;
use std::path::Path;

/// The generator seed of the train split (the evaluated benchmark uses seed 0 by default).
pub const TRAIN_SEED: u64 = 0x7261_696e; // "rain", as in "train"

/// Candidates drawn at most while looking for demonstrations.
const MAX_CANDIDATES: u64 = 5_000;

/// One demonstration: a task in words with its ground truth.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Demonstration {
    /// u_i, the task text (`[Goal] …\n[Initial State] …`).
    pub text: String,
    /// z_i, the ground-truth Z text.
    pub z: String,
    /// The same task as a complete PDDL problem file.
    pub problem: String,
}

/// The first `k` train-split demonstrations of a benchmark domain whose Z is not in `exclude`.
///
/// ```
/// use plahx_translate::{demos::train_split, TargetDomain};
/// let d = TargetDomain::builtin(plahx_domains::Domain::Blocks);
/// let shots = train_split(&d, 2, &Default::default()).unwrap();
/// assert_eq!(shots.len(), 2);
/// assert!(shots[0].text.starts_with("[Goal]") && shots[0].z.starts_with("(:objects"));
/// ```
pub fn train_split(
    domain: &TargetDomain,
    k: usize,
    exclude: &HashSet<String>,
) -> Result<Vec<Demonstration>, TranslateError> {
    let Some(d) = domain.builtin else {
        return Err(TranslateError::Config(format!(
            "domain `{}` is not one of the benchmark's: give demonstrations with --examples DIR \
             (a directory written by `plahx bench generate`), or --shots 0",
            domain.name
        )));
    };
    let mut out = Vec::with_capacity(k);
    let mut seen = HashSet::new();
    let mut next = 0u64;
    while out.len() < k {
        if next >= MAX_CANDIDATES {
            return Err(TranslateError::Config(format!(
                "only {} of {k} demonstrations for {} after {next} candidates",
                out.len(),
                domain.name
            )));
        }
        let inst = candidate(d, TRAIN_SEED, next).map_err(TranslateError::Config)?;
        next += 1;
        let Some(inst) = inst else { continue };
        let z = inst.abstraction.to_string();
        if exclude.contains(&z) || !seen.insert(z.clone()) {
            continue;
        }
        let id = format!("{}-train-{:04}", d.name(), out.len() + 1);
        out.push(Demonstration {
            text: inst.task.file_text().trim_end().to_string(),
            problem: inst.abstraction.to_problem(d.name(), &id),
            z,
        });
    }
    Ok(out)
}

/// The first `k` demonstrations of a benchmark directory, skipping any whose Z is in `exclude`.
pub fn from_dir(
    dir: &Path,
    k: usize,
    exclude: &HashSet<String>,
) -> Result<Vec<Demonstration>, TranslateError> {
    let index = dir.join("index.jsonl");
    let text = std::fs::read_to_string(&index)
        .map_err(|e| TranslateError::Config(format!("cannot read {}: {e}", index.display())))?;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if out.len() == k {
            break;
        }
        if line.trim().is_empty() {
            continue;
        }
        let v: Value = serde_json::from_str(line)
            .map_err(|e| TranslateError::Config(format!("{}:{}: {e}", index.display(), n + 1)))?;
        let read = |key: &str| -> Result<String, TranslateError> {
            let rel = v[key].as_str().ok_or_else(|| {
                TranslateError::Config(format!(
                    "{}:{}: field `{key}` is missing",
                    index.display(),
                    n + 1
                ))
            })?;
            std::fs::read_to_string(dir.join(rel)).map_err(|e| {
                TranslateError::Config(format!("cannot read {}: {e}", dir.join(rel).display()))
            })
        };
        let z = read("abstraction")?;
        if exclude.contains(&z) {
            continue;
        }
        out.push(Demonstration {
            text: read("task_file")?.trim_end().to_string(),
            z,
            problem: read("problem")?,
        });
    }
    Ok(out)
}
