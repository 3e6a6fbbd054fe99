//! Out-of-distribution NL/PDDL pairs for the translation stage: the blocksworld tasks of
//! PlanBench and of LLM+P, each turned into an abstraction Z of *our* Blocks domain.
//!
//! Their language is not the benchmark's ("As initial conditions I have that, the red block is
//! clear, …" in PlanBench; "b2 is on top of b5. … Your goal is to move the blocks." in LLM+P),
//! which is the point: a translator trained on the generated benchmark meets them as new
//! phrasings of the same domain. Both use the four classic operators, so the conversion renames
//! predicates (LLM+P's `on-table`, `arm-empty`) and, for PlanBench, objects (its problem files
//! say `a`, its sentences and plans "red block": the configuration's `encoded_objects` maps one
//! to the other; Z uses the colour, as PlanBench's plans do).
//!
//! The files are read from wherever the caller keeps them (the project's tests read
//! `../shared/benchmarks`); nothing of them is part of this crate.

use plahx_core::abstraction::{Abstraction, Literal, TypedObject};
use plahx_core::pddl::{parse_task, Diagnostic, SourceFile};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One natural-language task with its ground truth in our Blocks domain.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NlPddlPair {
    /// `planbench/blocksworld/instance-2`, `llm-pddl/blocksworld/p01`.
    pub id: String,
    /// `planbench` or `llm-pddl`.
    pub source: String,
    /// The task in the source's own words (initial state and goal).
    pub nl: String,
    /// The source's PDDL problem file.
    pub problem_file: PathBuf,
    /// The ground truth as Z of our Blocks domain.
    pub abstraction: Abstraction,
    /// A plan from the source, in our domain's actions, where it gives one.
    pub plan: Option<Vec<String>>,
}

fn read(path: &Path) -> Result<SourceFile, Diagnostic> {
    SourceFile::read(path)
}

/// Renames a task of a classic 4-operator blocksworld into our Blocks vocabulary.
fn to_our_blocks(
    domain: &SourceFile,
    problem: &SourceFile,
    objects: &dyn Fn(&str) -> String,
) -> Result<Abstraction, Diagnostic> {
    let (task, _) = parse_task(domain, problem)?;
    let z = Abstraction::from_task(&task);
    let predicate = |p: &str| -> Result<String, Diagnostic> {
        Ok(match p {
            "on" | "ontable" | "clear" | "holding" | "handempty" => p.to_string(),
            "on-table" => "ontable".into(),
            "arm-empty" => "handempty".into(),
            other => {
                return Err(Diagnostic::plain(format!(
                    "{}: predicate `{other}` has no counterpart in the Blocks domain",
                    problem.name()
                )))
            }
        })
    };
    let lit = |l: &Literal| -> Result<Literal, Diagnostic> {
        Ok(Literal {
            positive: l.positive,
            predicate: predicate(&l.predicate)?,
            args: l.args.iter().map(|a| objects(a)).collect(),
        })
    };
    Ok(Abstraction {
        objects: z
            .objects
            .iter()
            .map(|o| TypedObject {
                name: objects(&o.name),
                ty: "block".into(),
            })
            .collect(),
        init: z.init.iter().map(lit).collect::<Result<_, _>>()?,
        goal: z.goal.iter().map(lit).collect::<Result<_, _>>()?,
    })
}

/// PlanBench's `encoded_objects` map of a configuration file: `a` → `red` (from "red block").
fn encoded_objects(config: &SourceFile) -> Result<BTreeMap<String, String>, Diagnostic> {
    let text = config.text();
    let err = || Diagnostic::plain(format!("{}: no `encoded_objects` map", config.name()));
    let at = text
        .lines()
        .position(|l| l.trim_start().starts_with("encoded_objects:"))
        .ok_or_else(err)?;
    let rest: String = text.lines().skip(at).collect::<Vec<_>>().join("\n");
    let open = rest.find('{').ok_or_else(err)?;
    let close = rest[open..].find('}').ok_or_else(err)? + open;
    let map: BTreeMap<String, String> = serde_json::from_str(&rest[open..=close])
        .map_err(|e| Diagnostic::plain(format!("{}: `encoded_objects`: {e}", config.name())))?;
    Ok(map
        .into_iter()
        .map(|(k, v)| (k, crate::text::pddl_name(v.trim_end_matches(" block"))))
        .collect())
}

/// The instance's own statement: the last `[STATEMENT]` of the few-shot query, up to its plan.
fn last_statement(query: &str) -> Option<String> {
    let s = query.rsplit("[STATEMENT]").next()?;
    let s = s.split("My plan is as follows").next()?;
    Some(s.trim().to_string())
}

/// Loads PlanBench's blocksworld plan-generation pairs (`blocksworld` and `blocksworld_3`):
/// `root` is the folder holding `plan-bench/`.
pub fn load_planbench(root: &Path) -> Result<Vec<NlPddlPair>, Diagnostic> {
    let pb = root.join("plan-bench");
    let domain = read(&pb.join("instances/blocksworld/generated_domain.pddl"))?;
    let mut out = Vec::new();
    for (set, dir) in [
        ("blocksworld", "generated_basic"),
        ("blocksworld_3", "generated_basic_3"),
    ] {
        let config = read(&pb.join(format!("configs/{set}.yaml")))?;
        let names = encoded_objects(&config)?;
        let prompts = read(&pb.join(format!("prompts/{set}/task_1_plan_generation.json")))?;
        let json: serde_json::Value = serde_json::from_str(prompts.text())
            .map_err(|e| Diagnostic::plain(format!("{}: {e}", prompts.name())))?;
        let instances = json["instances"].as_array().ok_or_else(|| {
            Diagnostic::plain(format!("{}: no `instances` array", prompts.name()))
        })?;
        for inst in instances {
            let bad = |what: &str| {
                Diagnostic::plain(format!("{}: an instance without {what}", prompts.name()))
            };
            let id = inst["instance_id"]
                .as_u64()
                .ok_or_else(|| bad("`instance_id`"))?;
            let nl = last_statement(inst["query"].as_str().ok_or_else(|| bad("`query`"))?)
                .ok_or_else(|| bad("a `[STATEMENT]`"))?;
            let plan_text = inst["ground_truth_plan"]
                .as_str()
                .ok_or_else(|| bad("`ground_truth_plan`"))?;
            let problem_file = pb.join(format!("instances/blocksworld/{dir}/instance-{id}.pddl"));
            let problem = read(&problem_file)?;
            let rename = |o: &str| names.get(o).cloned().unwrap_or_else(|| o.to_string());
            let abstraction = to_our_blocks(&domain, &problem, &rename)?;
            let plan: Vec<String> = plan_text
                .lines()
                .map(str::trim)
                .filter(|l| !l.is_empty() && !l.starts_with(';'))
                .map(|l| l.to_lowercase())
                .collect();
            out.push(NlPddlPair {
                id: format!("planbench/{set}/instance-{id}"),
                source: "planbench".into(),
                nl,
                problem_file,
                abstraction,
                plan: Some(plan),
            });
        }
    }
    Ok(out)
}

/// LLM+P's solution notation (`unstack b3 from b2,`) as our actions.
fn llm_pddl_plan(src: &SourceFile) -> Result<Vec<String>, Diagnostic> {
    let mut out = Vec::new();
    for (i, line) in src.text().lines().enumerate() {
        let w: Vec<&str> = line
            .trim()
            .trim_end_matches(',')
            .split_whitespace()
            .collect();
        let a = match w.as_slice() {
            [] => continue,
            ["pickup", x] => format!("(pick-up {x})"),
            ["putdown", x] => format!("(put-down {x})"),
            ["stack", x, "on", y] => format!("(stack {x} {y})"),
            ["unstack", x, "from", y] => format!("(unstack {x} {y})"),
            _ => {
                return Err(Diagnostic::plain(format!(
                    "{}:{}: unrecognised step `{}`",
                    src.name(),
                    i + 1,
                    line.trim()
                )))
            }
        };
        out.push(a);
    }
    Ok(out)
}

/// Loads LLM+P's blocksworld pairs (`pNN.nl` / `pNN.pddl`, and `p_example` with its solution):
/// `root` is the folder holding `domains/`.
pub fn load_llm_pddl(root: &Path) -> Result<Vec<NlPddlPair>, Diagnostic> {
    let dir = root.join("domains/blocksworld");
    let domain = read(&dir.join("domain.pddl"))?;
    let mut stems: Vec<String> = std::fs::read_dir(&dir)
        .map_err(|e| Diagnostic::plain(format!("cannot list {}: {e}", dir.display())))?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let stem = name.strip_suffix(".nl")?.to_string();
            (stem != "domain").then_some(stem)
        })
        .collect();
    stems.sort_by(|a, b| crate::text::natural_cmp(a, b));
    let mut out = Vec::new();
    for stem in stems {
        let nl = read(&dir.join(format!("{stem}.nl")))?;
        let problem_file = dir.join(format!("{stem}.pddl"));
        let problem = read(&problem_file)?;
        let abstraction = to_our_blocks(&domain, &problem, &|o: &str| o.to_string())?;
        let sol = dir.join(format!("{stem}.sol"));
        let plan = if sol.is_file() {
            Some(llm_pddl_plan(&read(&sol)?)?)
        } else {
            None
        };
        out.push(NlPddlPair {
            id: format!("llm-pddl/blocksworld/{stem}"),
            source: "llm-pddl".into(),
            nl: nl.text().trim().to_string(),
            problem_file,
            abstraction,
            plan,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn llm_pddl_notation() {
        let src = SourceFile::new(
            "p.sol",
            "unstack b3 from b2,\nputdown b3,\npickup b4,\nstack b4 on b3\n",
        );
        assert_eq!(
            llm_pddl_plan(&src).unwrap(),
            [
                "(unstack b3 b2)",
                "(put-down b3)",
                "(pick-up b4)",
                "(stack b4 b3)"
            ]
        );
        let bad = SourceFile::new("p.sol", "fly b1\n");
        assert!(llm_pddl_plan(&bad)
            .unwrap_err()
            .message
            .starts_with("p.sol:1:"));
    }

    #[test]
    fn statement_is_the_last_one() {
        let q = "[STATEMENT]\nfirst\nMy plan is as follows:\n[PLAN]\nx\n[PLAN END]\n[STATEMENT]\nAs initial conditions I have that, a.\nMy goal is to have that b.\n\nMy plan is as follows:\n\n[PLAN]\n";
        assert_eq!(
            last_statement(q).unwrap(),
            "As initial conditions I have that, a.\nMy goal is to have that b."
        );
    }
}
