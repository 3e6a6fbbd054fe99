//! The benchmark generator: samples tasks of one domain, renders them in the paper's phrasing,
//! solves them optimally, and keeps those whose optimal length lies in the paper's range.
//!
//! Determinism: candidate `k` draws from its own ChaCha8 stream (seed, stream `k`), so it is a
//! pure function of `(seed, k)`; candidates are evaluated in parallel batches and accepted in
//! index order, skipping a task whose abstraction Z repeats an accepted one (a paraphrase of
//! a task already in the set). The same seed gives the same files on any number of threads.
//!
//! Every candidate is also read back: its rendered text is parsed by the domain's parser and
//! must give exactly the scene's abstraction Z. A mismatch is a bug in a renderer or parser
//! and stops the generator.

use crate::measure::{measure, task_of, Measures};
use crate::{blocks, grippers, hanoi, rearrangement, Domain, Scene, TaskText};
use plahx_core::abstraction::Abstraction;
use plahx_core::pddl::{SourceFile, Span};
use plahx_core::plan::format_plan;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::{BTreeMap, HashSet};
use std::io;
use std::path::Path;

/// Expansion limit of the optimal search on a candidate.
const MAX_EXPANSIONS: u64 = 500_000;

/// What to generate.
#[derive(Clone, Debug)]
pub struct GenerateOptions {
    /// The domain to generate.
    pub domain: Domain,
    /// Number of instances (default: the paper's m).
    pub count: usize,
    /// The seed of every candidate's random stream.
    pub seed: u64,
}

impl GenerateOptions {
    /// The paper's count for `domain`, with seed 0.
    pub fn paper(domain: Domain) -> GenerateOptions {
        GenerateOptions {
            domain,
            count: domain.paper().count,
            seed: 0,
        }
    }
}

/// One generated instance.
#[derive(Clone, Debug)]
pub struct Instance {
    /// `<domain>-NNNN`.
    pub id: String,
    /// The task in natural language.
    pub task: TaskText,
    /// The ground-truth abstraction Z.
    pub abstraction: Abstraction,
    /// The PDDL problem text.
    pub problem: String,
    /// Optimal plan, |S|, |A|.
    pub measures: Measures,
    /// The candidate index it was drawn as.
    pub candidate: u64,
}

/// Progress of a run, reported after each batch.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Instances accepted so far.
    pub accepted: usize,
    /// Instances asked for.
    pub wanted: usize,
    /// Candidates drawn so far.
    pub candidates: u64,
}

/// Splits a `task.txt` text into its goal and observation spans.
pub fn task_spans(text: &str) -> Option<(Span, Span)> {
    let g = text.find("[Goal]")? + "[Goal]".len();
    let i_tag = text.find("[Initial State]")?;
    let g_end = text[..i_tag].trim_end().len();
    let i = i_tag + "[Initial State]".len();
    let i_end = text.trim_end().len();
    Some((Span::new(g, g_end.max(g)), Span::new(i, i_end.max(i))))
}

fn sample(domain: Domain, rng: &mut ChaCha8Rng) -> Option<Box<dyn Scene>> {
    Some(match domain {
        Domain::Blocks => Box::new(blocks::sample(rng, &blocks::SampleConfig::default())),
        Domain::Hanoi => Box::new(hanoi::sample(rng, &hanoi::SampleConfig::default())),
        Domain::Grippers => Box::new(grippers::sample(rng, &grippers::SampleConfig::default())?),
        Domain::Rearrangement => Box::new(rearrangement::sample(
            rng,
            &rearrangement::SampleConfig::default(),
        )),
    })
}

/// Draws candidate `k`: `Ok(None)` when it is rejected, `Err` on an internal inconsistency.
pub fn candidate(domain: Domain, seed: u64, k: u64) -> Result<Option<Instance>, String> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(k);
    let Some(scene) = sample(domain, &mut rng) else {
        return Ok(None);
    };
    let task = scene.render(&mut rng);
    let z = scene.abstraction();
    // Read the text back: it must say exactly what Z says.
    let text = task.file_text();
    let src = SourceFile::new("task.txt", text.clone());
    let (g, i) = task_spans(&text).ok_or("task text without tags")?;
    let back = domain
        .parse(&src, g, i)
        .map_err(|d| format!("candidate {k}: the generated text does not parse:\n{d}\n{text}"))?;
    if back.abstraction() != z {
        return Err(format!(
            "candidate {k}: the generated text parses to a different task:\n{text}\nexpected\n{z}\nparsed\n{}",
            back.abstraction()
        ));
    }
    let id = "task";
    let problem = z.to_problem(domain.name(), id);
    let lifted = task_of(domain, &SourceFile::new("problem.pddl", problem.clone()))
        .map_err(|d| format!("candidate {k}: the problem does not check:\n{d}"))?;
    let Ok(m) = measure(&lifted, Some(MAX_EXPANSIONS)) else {
        return Ok(None);
    };
    let (lo, hi) = domain.paper().plan_length;
    if m.optimal_length < lo.max(1) || m.optimal_length > hi {
        return Ok(None);
    }
    Ok(Some(Instance {
        id: String::new(),
        task,
        abstraction: z,
        problem,
        measures: m,
        candidate: k,
    }))
}

/// Generates `opts.count` distinct instances.
pub fn generate(
    opts: &GenerateOptions,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Vec<Instance>, String> {
    let batch = 64 * rayon::current_num_threads().max(1) as u64;
    let limit = (opts.count as u64).saturating_mul(400).max(10_000);
    let mut out: Vec<Instance> = Vec::new();
    let mut seen: HashSet<String> = HashSet::new();
    let mut next = 0u64;
    while out.len() < opts.count {
        if next >= limit {
            return Err(format!(
                "only {} of {} instances after {next} candidates",
                out.len(),
                opts.count
            ));
        }
        let results: Vec<Result<Option<Instance>, String>> = (next..next + batch)
            .into_par_iter()
            .map(|k| candidate(opts.domain, opts.seed, k))
            .collect();
        next += batch;
        for r in results {
            let Some(mut inst) = r? else { continue };
            if out.len() == opts.count || !seen.insert(inst.abstraction.to_string()) {
                continue;
            }
            inst.id = format!("{}-{:04}", opts.domain.name(), out.len() + 1);
            inst.problem = inst.abstraction.to_problem(opts.domain.name(), &inst.id);
            out.push(inst);
        }
        progress(Progress {
            accepted: out.len(),
            wanted: opts.count,
            candidates: next,
        });
    }
    Ok(out)
}

/// Statistics of a generated set, beside the paper's.
#[derive(Clone, Debug, Serialize)]
pub struct Stats {
    /// The domain's name.
    pub domain: String,
    /// Number of instances.
    pub count: usize,
    /// Optimal plan lengths.
    pub plan_length: Range,
    /// Instances per optimal length.
    pub plan_length_histogram: BTreeMap<usize, usize>,
    /// |S| (see [`crate::measure`]).
    pub atoms: Range,
    /// Share of instances whose |S| lies in the paper's range.
    pub atoms_in_paper_range: f64,
    /// Reachable fluent facts plus true static atoms (the grounder's view of |S|).
    pub fluents: Range,
    /// |A|: ground actions.
    pub ground_actions: Range,
    /// The paper's m.
    pub paper_count: usize,
    /// The paper's range of plan lengths.
    pub paper_plan_length: (usize, usize),
    /// The paper's range of |S|.
    pub paper_atoms: (usize, usize),
    /// The paper's average |A| (its Table 3).
    pub paper_average_actions: f64,
}

/// Minimum, maximum and mean.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Range {
    /// Smallest value.
    pub min: usize,
    /// Largest value.
    pub max: usize,
    /// Arithmetic mean.
    pub mean: f64,
}

impl Range {
    fn of(v: impl Iterator<Item = usize> + Clone) -> Range {
        let n = v.clone().count().max(1);
        Range {
            min: v.clone().min().unwrap_or(0),
            max: v.clone().max().unwrap_or(0),
            mean: v.sum::<usize>() as f64 / n as f64,
        }
    }
}

impl std::fmt::Display for Range {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}–{} ({:.1})", self.min, self.max, self.mean)
    }
}

/// Computes the statistics of `instances` of `domain`.
pub fn stats(domain: Domain, instances: &[Instance]) -> Stats {
    let p = domain.paper();
    let m = instances.iter().map(|i| &i.measures);
    let mut hist = BTreeMap::new();
    for x in m.clone() {
        *hist.entry(x.optimal_length).or_insert(0) += 1;
    }
    let in_range = m
        .clone()
        .filter(|x| x.atoms >= p.atoms.0 && x.atoms <= p.atoms.1)
        .count();
    Stats {
        domain: domain.name().into(),
        count: instances.len(),
        plan_length: Range::of(m.clone().map(|x| x.optimal_length)),
        plan_length_histogram: hist,
        atoms: Range::of(m.clone().map(|x| x.atoms)),
        atoms_in_paper_range: in_range as f64 / instances.len().max(1) as f64,
        fluents: Range::of(m.clone().map(|x| x.fluents + x.static_atoms)),
        ground_actions: Range::of(m.clone().map(|x| x.ground_actions)),
        paper_count: p.count,
        paper_plan_length: p.plan_length,
        paper_atoms: p.atoms,
        paper_average_actions: p.average_actions,
    }
}

impl std::fmt::Display for Stats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{:<22} {:>22} {:>12}",
            self.domain, "generated (mean)", "paper"
        )?;
        writeln!(
            f,
            "{:<22} {:>22} {:>12}",
            "instances m", self.count, self.paper_count
        )?;
        writeln!(
            f,
            "{:<22} {:>22} {:>12}",
            "optimal plan length",
            self.plan_length.to_string(),
            format!("{}–{}", self.paper_plan_length.0, self.paper_plan_length.1)
        )?;
        writeln!(
            f,
            "{:<22} {:>22} {:>12}",
            "|S| ground atoms",
            self.atoms.to_string(),
            format!("{}–{}", self.paper_atoms.0, self.paper_atoms.1)
        )?;
        writeln!(
            f,
            "{:<22} {:>21.1}% {:>12}",
            "|S| in paper's range",
            self.atoms_in_paper_range * 100.0,
            ""
        )?;
        writeln!(
            f,
            "{:<22} {:>22} {:>12}",
            "reachable + static",
            self.fluents.to_string(),
            ""
        )?;
        writeln!(
            f,
            "{:<22} {:>22} {:>12}",
            "|A| ground actions",
            self.ground_actions.to_string(),
            format!("avg {:.2}*", self.paper_average_actions)
        )?;
        let hist: Vec<String> = self
            .plan_length_histogram
            .iter()
            .map(|(l, n)| format!("{l}:{n}"))
            .collect();
        writeln!(f, "plan lengths (length:instances) {}", hist.join(" "))?;
        write!(
            f,
            "* the paper's Table 3: average |A| during its search, not the ground count"
        )
    }
}

/// Writes the benchmark: `dir/domain.pddl`, `dir/index.jsonl`, `dir/stats.json` and per
/// instance `dir/<id>/task.txt`, `abstraction.txt`, `problem.pddl`, `optimal.plan`.
pub fn write_benchmark(dir: &Path, domain: Domain, instances: &[Instance]) -> io::Result<()> {
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join("domain.pddl"), domain.pddl())?;
    let mut index = String::new();
    for inst in instances {
        let d = dir.join(&inst.id);
        std::fs::create_dir_all(&d)?;
        std::fs::write(d.join("task.txt"), inst.task.file_text())?;
        std::fs::write(d.join("abstraction.txt"), inst.abstraction.to_string())?;
        std::fs::write(d.join("problem.pddl"), &inst.problem)?;
        std::fs::write(
            d.join("optimal.plan"),
            format_plan(&inst.measures.optimal_plan),
        )?;
        let m = &inst.measures;
        let line = serde_json::json!({
            "id": inst.id,
            "domain": domain.name(),
            "task": format!("{} {}", inst.task.goal, inst.task.init),
            "goal": inst.task.goal,
            "observation": inst.task.init,
            "task_file": format!("{}/task.txt", inst.id),
            "abstraction": format!("{}/abstraction.txt", inst.id),
            "problem": format!("{}/problem.pddl", inst.id),
            "optimal_plan": format!("{}/optimal.plan", inst.id),
            "optimal_length": m.optimal_length,
            "atoms": m.atoms,
            "fluents": m.fluents,
            "static_atoms": m.static_atoms,
            "ground_actions": m.ground_actions,
            "objects": inst.abstraction.objects.len(),
            "candidate": inst.candidate,
        });
        index.push_str(&line.to_string());
        index.push('\n');
    }
    std::fs::write(dir.join("index.jsonl"), index)?;
    let s = serde_json::to_string_pretty(&stats(domain, instances)).map_err(io::Error::other)?;
    std::fs::write(dir.join("stats.json"), s + "\n")
}
