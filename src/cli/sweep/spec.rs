//! A sweep's spec (TOML) and the jobs it expands to.
//!
//! [`Spec`] is the file as written: where the instances are (`bench` directories of
//! `plahx bench generate`/`import-saycanpay`, `problems` globs of plain PDDL, `[[generate]]`
//! paper-domain sets made on the spot), which planners, seeds and time limit, the `[plahx]`
//! base configuration and the `[grid]` of PlahxConfig keys. [`expand`] turns it into
//! [`Job`]s: the cross product instances × planners × (for plahx) grid cells × seeds.
//!
//! A job's id is a hash of what the job is — the domain's and problem's texts, the planner,
//! the spec-level parameters (base table, grid cell, heuristic), the seed and the limits — not
//! of file paths or of the defaults the binary fills in, so the same job has the same id in
//! every run of the spec, on every machine.

use plahx_core::plahx::PlahxConfig;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The spec file as written.
#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// What the sweep is for (the report's title).
    #[serde(default)]
    pub title: Option<String>,
    /// Benchmark directories (domain.pddl + index.jsonl), relative to the spec file.
    #[serde(default)]
    pub bench: Vec<PathBuf>,
    /// The first N instances of each bench directory, `problems` glob and generated set.
    #[serde(default)]
    pub instances: Option<usize>,
    #[serde(default)]
    pub problems: Vec<ProblemSet>,
    /// Paper-domain sets generated into OUT/generated before the sweep.
    #[serde(default)]
    pub generate: Vec<GenerateSet>,
    pub planners: Vec<String>,
    #[serde(default = "default_seeds")]
    pub seeds: Vec<u64>,
    /// Seconds per job (wall clock for ours, Fast Downward's own CPU limit).
    #[serde(default = "default_time_limit")]
    pub time_limit: f64,
    /// Heuristic of astar/gbfs.
    #[serde(default = "default_heuristic")]
    pub heuristic: String,
    /// Placement of plahx jobs: auto, always, never.
    #[serde(default = "default_spread")]
    pub spread: String,
    /// PlahxConfig keys every plahx job starts from.
    #[serde(default)]
    pub plahx: toml::Table,
    /// PlahxConfig keys → lists of values; plahx jobs run the cross product.
    #[serde(default)]
    pub grid: BTreeMap<String, Vec<toml::Value>>,
}

fn default_seeds() -> Vec<u64> {
    vec![0]
}
fn default_time_limit() -> f64 {
    60.0
}
fn default_heuristic() -> String {
    "ff".into()
}
fn default_spread() -> String {
    "auto".into()
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct ProblemSet {
    pub domain: PathBuf,
    /// A glob of problem files, e.g. `ipc/blocks/probBLOCKS-1*.pddl`.
    pub problems: String,
    /// The group name in results (default: the domain file's directory name).
    #[serde(default)]
    pub group: Option<String>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct GenerateSet {
    /// blocks, hanoi, grippers or rearrangement.
    pub domain: String,
    pub count: usize,
    #[serde(default)]
    pub seed: u64,
}

/// One planning task of the sweep.
#[derive(Clone, Debug)]
pub struct Instance {
    /// `paper/blocks`, `ipc/blocks`, a bench directory's name…
    pub group: String,
    pub name: String,
    pub domain: PathBuf,
    pub problem: PathBuf,
    pub domain_pddl: String,
    pub problem_pddl: String,
}

/// One job: an instance, a planner, its parameters and a seed.
#[derive(Clone, Debug)]
pub struct Job {
    pub id: String,
    pub instance: usize,
    pub planner: String,
    /// The grid cell (plahx) or `heuristic` (astar/gbfs); what the report groups by.
    pub params: BTreeMap<String, serde_json::Value>,
    /// `None` for deterministic planners (they run once per instance).
    pub seed: Option<u64>,
    /// The full PlahxConfig as TOML (plahx only).
    pub config_toml: String,
}

/// Why a spec cannot run.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Parse { path: String, message: String },
    #[error("{path}: {field}: {message}")]
    Field {
        path: String,
        field: String,
        message: String,
    },
}

const OUR_PLANNERS: [&str; 3] = ["plahx", "astar", "gbfs"];

impl Spec {
    /// Reads and checks a spec file.
    pub fn read(path: &Path) -> Result<Spec, SpecError> {
        let text = std::fs::read_to_string(path).map_err(|source| SpecError::Read {
            path: path.display().to_string(),
            source,
        })?;
        let spec: Spec = toml::from_str(&text).map_err(|e| SpecError::Parse {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        spec.check(&path.display().to_string())?;
        Ok(spec)
    }

    /// Checks planners, seeds, limits and every grid value; `path` names the spec in errors.
    pub fn check(&self, path: &str) -> Result<(), SpecError> {
        let field = |field: &str, message: String| SpecError::Field {
            path: path.to_string(),
            field: field.to_string(),
            message,
        };
        if self.planners.is_empty() {
            return Err(field("planners", "name at least one planner".into()));
        }
        for p in &self.planners {
            if !OUR_PLANNERS.contains(&p.as_str())
                && plahx_worker::fast_downward::configuration(p).is_none()
            {
                let fd: Vec<&str> = plahx_worker::fast_downward::CONFIGURATIONS
                    .iter()
                    .map(|c| c.0)
                    .collect();
                return Err(field(
                    "planners",
                    format!(
                        "unknown planner `{p}` (known: plahx, astar, gbfs, {})",
                        fd.join(", ")
                    ),
                ));
            }
        }
        if self.seeds.is_empty() {
            return Err(field("seeds", "give at least one seed".into()));
        }
        if self.time_limit.is_nan() || self.time_limit <= 0.0 {
            return Err(field("time_limit", "must be a positive number".into()));
        }
        if !["auto", "always", "never"].contains(&self.spread.as_str()) {
            return Err(field(
                "spread",
                format!("`{}`: expected auto, always or never", self.spread),
            ));
        }
        for (key, values) in &self.grid {
            if values.is_empty() {
                return Err(field(&format!("grid.{key}"), "an empty list".into()));
            }
            for (i, v) in values.iter().enumerate() {
                let mut t = self.plahx.clone();
                t.insert(key.clone(), v.clone());
                plahx_config(&t, 0).map_err(|m| field(&format!("grid.{key}[{i}]"), m))?;
            }
        }
        plahx_config(&self.plahx, 0).map_err(|m| field("plahx", m))?;
        Ok(())
    }

    /// The grid's cells: every combination of one value per key (one empty cell for none).
    pub fn cells(&self) -> Vec<BTreeMap<String, toml::Value>> {
        let mut cells = vec![BTreeMap::new()];
        for (key, values) in &self.grid {
            cells = cells
                .into_iter()
                .flat_map(|c| {
                    values.iter().map(move |v| {
                        let mut c = c.clone();
                        c.insert(key.clone(), v.clone());
                        c
                    })
                })
                .collect();
        }
        cells
    }
}

/// The PlahxConfig of a base table with a seed, checked; the message names the key.
fn plahx_config(table: &toml::Table, seed: u64) -> Result<PlahxConfig, String> {
    let mut t = table.clone();
    t.insert("seed".into(), toml::Value::Integer(seed as i64));
    let text = toml::to_string(&t).map_err(|e| e.to_string())?;
    let c = PlahxConfig::from_toml(&text).map_err(|e| e.to_string())?;
    c.check().map_err(|e| e.to_string())?;
    Ok(c)
}

/// Every job of the spec over `instances`, in a stable order (instance, planner, cell, seed).
pub fn expand(spec: &Spec, instances: &[Instance]) -> Vec<Job> {
    let cells = spec.cells();
    let mut jobs = Vec::new();
    for (i, inst) in instances.iter().enumerate() {
        for planner in &spec.planners {
            if planner == "plahx" {
                for cell in &cells {
                    for &seed in &spec.seeds {
                        let mut table = spec.plahx.clone();
                        table.extend(cell.clone());
                        let config = plahx_config(&table, seed).expect("checked by Spec::check");
                        let params = cell
                            .iter()
                            .map(|(k, v)| (k.clone(), toml_to_json(v)))
                            .collect();
                        jobs.push(job(
                            spec,
                            i,
                            inst,
                            planner,
                            params,
                            Some(seed),
                            &table,
                            config,
                        ));
                    }
                }
            } else {
                let mut params = BTreeMap::new();
                if OUR_PLANNERS.contains(&planner.as_str()) {
                    params.insert("heuristic".into(), spec.heuristic.clone().into());
                }
                let config = PlahxConfig::default();
                let table = toml::Table::new();
                jobs.push(job(spec, i, inst, planner, params, None, &table, config));
            }
        }
    }
    jobs
}

#[allow(clippy::too_many_arguments)]
fn job(
    spec: &Spec,
    index: usize,
    inst: &Instance,
    planner: &str,
    params: BTreeMap<String, serde_json::Value>,
    seed: Option<u64>,
    table: &toml::Table,
    config: PlahxConfig,
) -> Job {
    let identity = serde_json::json!({
        "domain": inst.domain_pddl,
        "problem": inst.problem_pddl,
        "planner": planner,
        "plahx": if planner == "plahx" { toml_to_json(&toml::Value::Table(table.clone())) } else { serde_json::Value::Null },
        "params": params,
        "seed": seed,
        "time_limit": spec.time_limit,
    });
    Job {
        id: job_id(&identity),
        instance: index,
        planner: planner.to_string(),
        params,
        seed,
        config_toml: if planner == "plahx" {
            toml::to_string(&config).expect("configs serialise")
        } else {
            String::new()
        },
    }
}

/// FNV-1a (64 bit) of the canonical JSON of what the job is; `serde_json` writes object keys
/// in sorted order (no `preserve_order`), so equal content gives equal text.
pub fn job_id(identity: &serde_json::Value) -> String {
    let text = identity.to_string();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("s{h:016x}")
}

pub fn toml_to_json(v: &toml::Value) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
}

/// Reads every instance the spec names; relative paths are taken from `base` (the spec's
/// directory), generated sets are written under `generated`.
pub fn instances(spec: &Spec, base: &Path, generated: &Path) -> Result<Vec<Instance>, String> {
    let limit = spec.instances.unwrap_or(usize::MAX);
    let mut out = Vec::new();
    let mut dirs: Vec<(String, PathBuf)> = spec
        .bench
        .iter()
        .map(|d| {
            let d = base.join(d);
            (dir_name(&d), d)
        })
        .collect();
    for g in &spec.generate {
        let d = generate_set(g, generated)?;
        dirs.push((format!("paper/{}", g.domain), d));
    }
    for (group, dir) in dirs {
        out.extend(bench_dir(&group, &dir, limit)?);
    }
    for set in &spec.problems {
        out.extend(problem_set(set, base, limit)?);
    }
    if out.is_empty() {
        return Err("the spec names no instances (bench, problems or generate)".into());
    }
    Ok(out)
}

fn dir_name(d: &Path) -> String {
    d.file_name()
        .map_or_else(|| d.display().to_string(), |n| n.to_string_lossy().into())
}

fn read(path: &Path) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

fn bench_dir(group: &str, dir: &Path, limit: usize) -> Result<Vec<Instance>, String> {
    let index = dir.join("index.jsonl");
    let text = read(&index)?;
    let domain = dir.join("domain.pddl");
    let domain_pddl = read(&domain)?;
    let mut out = Vec::new();
    for (n, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        if out.len() >= limit {
            break;
        }
        let v: serde_json::Value = serde_json::from_str(line)
            .map_err(|e| format!("{}:{}: {e}", index.display(), n + 1))?;
        let (Some(id), Some(problem)) = (v["id"].as_str(), v["problem"].as_str()) else {
            return Err(format!(
                "{}:{}: an entry needs `id` and `problem`",
                index.display(),
                n + 1
            ));
        };
        let problem = dir.join(problem);
        out.push(Instance {
            group: group.to_string(),
            name: id.to_string(),
            domain: domain.clone(),
            problem_pddl: read(&problem)?,
            problem,
            domain_pddl: domain_pddl.clone(),
        });
    }
    Ok(out)
}

fn problem_set(set: &ProblemSet, base: &Path, limit: usize) -> Result<Vec<Instance>, String> {
    let domain = base.join(&set.domain);
    let domain_pddl = read(&domain)?;
    let pattern = base.join(&set.problems);
    let pattern = pattern.to_string_lossy();
    let mut files: Vec<PathBuf> = glob::glob(&pattern)
        .map_err(|e| format!("problems = \"{}\": {e}", set.problems))?
        .filter_map(Result::ok)
        .filter(|p| p.is_file() && *p != domain)
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(format!("problems = \"{}\" matches no file", set.problems));
    }
    let group = set
        .group
        .clone()
        .unwrap_or_else(|| domain.parent().map_or_else(|| "problems".into(), dir_name));
    files
        .into_iter()
        .take(limit)
        .map(|p| {
            Ok(Instance {
                group: group.clone(),
                name: p
                    .file_stem()
                    .map_or_else(String::new, |s| s.to_string_lossy().into()),
                domain: domain.clone(),
                domain_pddl: domain_pddl.clone(),
                problem_pddl: read(&p)?,
                problem: p,
            })
        })
        .collect()
}

fn generate_set(g: &GenerateSet, generated: &Path) -> Result<PathBuf, String> {
    use plahx_domains::generate::{generate, write_benchmark, GenerateOptions};
    use plahx_domains::Domain;
    let domain = [
        Domain::Blocks,
        Domain::Hanoi,
        Domain::Grippers,
        Domain::Rearrangement,
    ]
    .into_iter()
    .find(|d| d.name() == g.domain)
    .ok_or_else(|| {
        format!(
            "generate: unknown domain `{}` (blocks, hanoi, grippers, rearrangement)",
            g.domain
        )
    })?;
    let dir = generated.join(format!("{}-n{}-s{}", g.domain, g.count, g.seed));
    if dir.join("index.jsonl").is_file() {
        return Ok(dir);
    }
    let opts = GenerateOptions {
        domain,
        count: g.count,
        seed: g.seed,
    };
    let tasks = generate(&opts, &|_| {})?;
    write_benchmark(&dir, domain, &tasks)
        .map_err(|e| format!("cannot write {}: {e}", dir.display()))?;
    Ok(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> Result<Spec, SpecError> {
        let s: Spec = toml::from_str(text).map_err(|e| SpecError::Parse {
            path: "t.toml".into(),
            message: e.to_string(),
        })?;
        s.check("t.toml")?;
        Ok(s)
    }

    fn instance(problem: &str) -> Instance {
        Instance {
            group: "g".into(),
            name: "p".into(),
            domain: "d.pddl".into(),
            problem: "p.pddl".into(),
            domain_pddl: "(define (domain d))".into(),
            problem_pddl: problem.into(),
        }
    }

    #[test]
    fn the_grid_is_a_cross_product_and_ids_are_stable() {
        let s = spec(
            "planners = [\"plahx\", \"astar\"]\nseeds = [0, 1]\n[grid]\npopulation = [2, 4]\nmax_subspace = [\"half\", 11]\n",
        )
        .unwrap();
        let insts = [instance("(a)"), instance("(b)")];
        let jobs = expand(&s, &insts);
        // per instance: 2 × 2 cells × 2 seeds plahx + one astar
        assert_eq!(jobs.len(), 2 * (2 * 2 * 2 + 1));
        let again = expand(&s, &insts);
        assert!(jobs.iter().zip(&again).all(|(a, b)| a.id == b.id));
        let mut ids: Vec<&str> = jobs.iter().map(|j| j.id.as_str()).collect();
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), jobs.len(), "ids are distinct");
        let c: PlahxConfig = PlahxConfig::from_toml(&jobs[0].config_toml).unwrap();
        assert_eq!(c.population, 2);
    }

    #[test]
    fn an_id_depends_on_content_not_order() {
        let a = spec("planners = [\"astar\"]\n").unwrap();
        let b = spec("planners = [\"gbfs\", \"astar\"]\n").unwrap();
        let i = [instance("(a)")];
        let ja = expand(&a, &i);
        let jb = expand(&b, &i);
        assert_eq!(ja[0].id, jb[1].id);
        assert_ne!(jb[0].id, jb[1].id);
    }

    #[test]
    fn bad_grid_values_name_the_key() {
        let e = spec("planners = [\"plahx\"]\n[grid]\npopulation = [2, \"many\"]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("grid.population[1]"), "{e}");
        let e = spec("planners = [\"plahx\"]\n[grid]\npopulaton = [2]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("grid.populaton"), "{e}");
        let e = spec("planners = [\"lama\"]\n").unwrap_err().to_string();
        assert!(e.contains("unknown planner `lama`"), "{e}");
        let e = spec("planners = [\"astar\"]\ntime_limt = 3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("time_limt") && e.contains("line 2"), "{e}");
    }
}
