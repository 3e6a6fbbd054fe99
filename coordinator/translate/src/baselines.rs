//! The paper's baselines, translated in the same harness as PLAHX (same backend, cache,
//! context budget and outcome classes); their planners run in the caller (Fast Downward).
//!
//! - **LLM-P** (LLM-P-FD, LLM-P-FF: one translation, two planners). LLM+P's layout: the
//!   predefined domain file once, then k demonstrations (u_i, full problem file p_i), then the
//!   query; the model writes the whole problem file, which is checked against the predefined
//!   domain.
//! - **ISR-LLM.** The model writes *both* the domain and the problem: the prompt gives the
//!   domain's description in words (its header comment) and k demonstrations (u_i, domain file
//!   and problem file), and a validator's feedback goes back to the model for up to
//!   [`ISR_ROUNDS`] self-refinement rounds (parse and check errors of either file, and the
//!   planner's failure), as the ISR-LLM paper's translator does. Then the generated model is
//!   planned, and its domain is compared with the predefined one.
//! - **Domain drift** ([`drift`]): following the paper's definition over a problem set Θ, the
//!   share of Θ's problems (each with its ground-truth plan) that do not carry over to the
//!   generated domain D′ — the problem does not check against D′, or its plan is not valid
//!   under D′. Drift(Θ, Θ′) > τ_d = 0.01 is the domain-drift class. [`structural_diff`] lists
//!   what differs (predicates, schemas, preconditions, effects) for the report.

use crate::demos::Demonstration;
use crate::error::{Failure, OutcomeClass, TranslateError};
use crate::extract::{self, Form};
use crate::prompt::Prompt;
use crate::target::TargetDomain;
use crate::translator::{Answer, Attempt, Translator};
use plahx_core::pddl::{parse_domain, DomainModel, LiftedTask, SourceFile};
use plahx_core::validate::validate_names;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// Self-refinement rounds of ISR-LLM after its first answer.
pub const ISR_ROUNDS: usize = 3;

/// τ_d, the drift threshold [paper: 0.01].
pub const DRIFT_THRESHOLD: f64 = 0.01;

/// Token cap of a baseline completion (a whole problem, or a domain and a problem).
pub const BASELINE_MAX_TOKENS: usize = 1536;

/// LLM+P's prompt: the domain file once, k (u_i, problem p_i), the query.
pub fn llm_p_prompt(domain: &TargetDomain, shots: &[Demonstration], query: &str) -> Prompt {
    let system = format!(
        "You translate a robot task written in English into a PDDL problem file for this \
         domain:\n{}\nAnswer with the complete problem file (define (problem ...) (:domain {}) \
         (:objects ...) (:init ...) (:goal ...)) and nothing else.",
        domain.pddl_without_comments(),
        domain.name
    );
    let pairs: Vec<(String, String)> = shots
        .iter()
        .map(|d| (d.text.clone(), d.problem.trim_end().to_string()))
        .collect();
    Prompt::few_shot(system, &pairs, query)
}

/// The domain's description in words: its header comment (empty when it has none).
pub fn domain_description(domain: &TargetDomain) -> String {
    domain
        .pddl
        .lines()
        .take_while(|l| l.trim_start().starts_with(';') || l.trim().is_empty())
        .map(|l| l.trim_start().trim_start_matches(';').trim())
        .collect::<Vec<_>>()
        .join("\n")
        .trim()
        .to_string()
}

/// ISR-LLM's prompt: the domain in words, k (u_i, domain file + problem p_i), the query.
pub fn isr_prompt(domain: &TargetDomain, shots: &[Demonstration], query: &str) -> Prompt {
    let system = format!(
        "You translate a robot task written in English into a PDDL model: first the domain \
         file, then the problem file. The domain, in words:\n{}\nAnswer with the two files \
         and nothing else.",
        domain_description(domain)
    );
    let model = domain.pddl_without_comments();
    let pairs: Vec<(String, String)> = shots
        .iter()
        .map(|d| {
            (
                d.text.clone(),
                format!("{}\n{}", model.trim_end(), d.problem.trim_end()),
            )
        })
        .collect();
    Prompt::few_shot(system, &pairs, query)
}

/// A problem file read out of a completion and checked against `domain`.
pub fn read_problem(domain: &DomainModel, completion: &str) -> Result<LiftedTask, Failure> {
    let src = extract::region(completion, Form::Define);
    let ast = plahx_core::pddl::parse_problem_ast(&src)
        .map_err(|d| Failure::at(OutcomeClass::SyntaxError, &d))?;
    let mut warnings = Vec::new();
    LiftedTask::from_ast(domain, &ast, &src, &mut warnings)
        .map_err(|d| Failure::at(OutcomeClass::SyntaxError, &d))
}

/// A domain and a problem read out of one completion (ISR-LLM), each checked.
pub fn read_model(completion: &str) -> Result<(DomainModel, String, LiftedTask), Failure> {
    let (d, p) = extract::domain_and_problem(completion);
    let d = d.ok_or_else(|| {
        Failure::new(
            OutcomeClass::SyntaxError,
            "the answer has no `(define (domain …))`",
        )
    })?;
    let p = p.ok_or_else(|| {
        Failure::new(
            OutcomeClass::SyntaxError,
            "the answer has no `(define (problem …))`",
        )
    })?;
    let (model, _) = parse_domain(&d).map_err(|e| Failure::at(OutcomeClass::SyntaxError, &e))?;
    let ast = plahx_core::pddl::parse_problem_ast(&p)
        .map_err(|e| Failure::at(OutcomeClass::SyntaxError, &e))?;
    let mut warnings = Vec::new();
    let task = LiftedTask::from_ast(&model, &ast, &p, &mut warnings)
        .map_err(|e| Failure::at(OutcomeClass::SyntaxError, &e))?;
    Ok((model, d.text().trim().to_string(), task))
}

/// Drift of a generated domain against a problem set with ground-truth plans.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Drift {
    /// |Θ ∖ Θ′| / |Θ|.
    pub value: f64,
    /// |Θ|.
    pub problems: usize,
    /// Problems that did not carry over.
    pub lost: usize,
    /// Drift(Θ, Θ′) > τ_d.
    pub drifted: bool,
    /// What differs structurally.
    pub differences: Vec<String>,
}

/// Drift(Θ, Θ′): the share of `problems` (PDDL text, ground-truth plan) of `original` that do
/// not check against `generated` or whose plan is not valid under it.
pub fn drift(
    original: &TargetDomain,
    generated_text: &str,
    problems: &[(String, Vec<String>)],
) -> Drift {
    let src = SourceFile::new("generated-domain.pddl", generated_text.to_string());
    let generated = parse_domain(&src).ok().map(|(m, _)| m);
    let mut lost = 0;
    for (problem, plan) in problems {
        let carried = generated.as_ref().is_some_and(|g| {
            // The domain's name is not semantics: point the problem at the generated name.
            let text = problem.replace(
                &format!("(:domain {})", original.name),
                &format!("(:domain {})", g.name),
            );
            let p = SourceFile::new("problem.pddl", text);
            plahx_core::pddl::parse_problem_ast(&p)
                .ok()
                .and_then(|ast| LiftedTask::from_ast(g, &ast, &p, &mut Vec::new()).ok())
                .is_some_and(|task| validate_names(&task, plan).is_ok_and(|v| v.is_valid()))
        });
        if !carried {
            lost += 1;
        }
    }
    let value = if problems.is_empty() {
        0.0
    } else {
        lost as f64 / problems.len() as f64
    };
    Drift {
        value,
        problems: problems.len(),
        lost,
        drifted: value > DRIFT_THRESHOLD,
        differences: match &generated {
            Some(g) => structural_diff(&original.model, g),
            None => vec!["the generated domain does not check".into()],
        },
    }
}

fn atom_shapes(d: &DomainModel, s: &plahx_core::pddl::Schema) -> [BTreeSet<String>; 4] {
    let shape = |atoms: &[plahx_core::pddl::LiftedAtom]| -> BTreeSet<String> {
        atoms
            .iter()
            .map(|a| {
                let args: Vec<String> = a
                    .args
                    .iter()
                    .map(|x| match x {
                        plahx_core::pddl::Arg::Param(i) => format!("?{i}"),
                        plahx_core::pddl::Arg::Object(o) => format!("c{o}"),
                    })
                    .collect();
                format!(
                    "({} {})",
                    d.predicates[a.predicate as usize].name,
                    args.join(" ")
                )
            })
            .collect()
    };
    [
        shape(&s.pre),
        shape(&s.pre_neg),
        shape(&s.add),
        shape(&s.del),
    ]
}

/// What differs between two domains: predicates (name and arity), schemas (by name),
/// and for each shared schema its preconditions and effects (parameters by position).
pub fn structural_diff(original: &DomainModel, generated: &DomainModel) -> Vec<String> {
    let preds = |d: &DomainModel| -> BTreeSet<(String, usize)> {
        d.predicates
            .iter()
            .map(|p| (p.name.clone(), p.params.len()))
            .collect()
    };
    let (po, pg) = (preds(original), preds(generated));
    let mut out = Vec::new();
    for (n, a) in po.difference(&pg) {
        out.push(format!("predicate ({n}/{a}) missing"));
    }
    for (n, a) in pg.difference(&po) {
        out.push(format!("predicate ({n}/{a}) added"));
    }
    for s in &original.schemas {
        let Some(g) = generated.schemas.iter().find(|g| g.name == s.name) else {
            out.push(format!("action {} missing", s.name));
            continue;
        };
        if g.params.len() != s.params.len() {
            out.push(format!(
                "action {}: {} parameters instead of {}",
                s.name,
                g.params.len(),
                s.params.len()
            ));
            continue;
        }
        let (a, b) = (atom_shapes(original, s), atom_shapes(generated, g));
        for (i, what) in [
            "precondition",
            "negative precondition",
            "add effect",
            "delete effect",
        ]
        .iter()
        .enumerate()
        {
            if a[i] != b[i] {
                out.push(format!(
                    "action {}: {what}s differ ({} vs {})",
                    s.name,
                    a[i].iter().cloned().collect::<Vec<_>>().join(" "),
                    b[i].iter().cloned().collect::<Vec<_>>().join(" ")
                ));
            }
        }
    }
    for g in &generated.schemas {
        if !original.schemas.iter().any(|s| s.name == g.name) {
            out.push(format!("action {} added", g.name));
        }
    }
    out
}

/// A baseline translation: rounds, the final failure, the checked problem (and, for ISR-LLM,
/// the generated domain's text).
#[derive(Clone, Debug)]
pub struct BaselineTranslation {
    /// Every round (LLM-P has one; ISR-LLM up to 1 + [`ISR_ROUNDS`]).
    pub attempts: Vec<Attempt>,
    /// The final failure (`None`: the files checked and the verifier accepted them).
    pub failure: Option<Failure>,
    /// The checked problem (under the predefined domain for LLM-P, the generated one for ISR).
    pub task: Option<LiftedTask>,
    /// ISR-LLM's generated domain.
    pub domain_text: Option<String>,
    /// The problem file's text.
    pub problem_text: Option<String>,
}

fn attempt_of(answer: &Answer, extracted: String, failure: Option<Failure>) -> Attempt {
    let c = &answer.completion;
    Attempt {
        completion: c.text.clone(),
        extracted,
        failure,
        prompt_tokens: c.prompt_tokens,
        completion_tokens: c.completion_tokens,
        max_tokens: answer.max_tokens,
        finish: (!answer.skipped).then_some(c.finish),
        prompt_seconds: c.prompt_seconds,
        generation_seconds: c.generation_seconds,
        reused_prompt_tokens: c.reused_prompt_tokens,
        cached: c.cached,
        completed_facts: 0,
    }
}

fn overflow(answer: &Answer) -> Failure {
    Failure::new(
        OutcomeClass::ContextOverflow,
        format!(
            "t(𝒫) + t(C(𝒫)) = {} + {} exceeds the context ℓ_max",
            answer.completion.prompt_tokens, answer.completion.completion_tokens
        ),
    )
}

/// LLM-P: one answer, a problem file checked against the predefined domain.
pub fn translate_llm_p(
    translator: &Translator,
    domain: &TargetDomain,
    shots: &[Demonstration],
    query: &str,
    truth: Option<&str>,
) -> Result<BaselineTranslation, TranslateError> {
    crate::translator::check_text(query)?;
    let prompt = llm_p_prompt(domain, shots, query);
    let answer = translator.ask(domain, &prompt, None, truth, BASELINE_MAX_TOKENS)?;
    let text = extract::region_text(&answer.completion.text, Form::Define);
    let (failure, task) = if answer.overflow {
        (Some(overflow(&answer)), None)
    } else {
        match read_problem(&domain.model, &answer.completion.text) {
            Ok(t) => (None, Some(t)),
            Err(f) => (Some(f), None),
        }
    };
    Ok(BaselineTranslation {
        attempts: vec![attempt_of(&answer, text.clone(), failure.clone())],
        failure,
        task,
        domain_text: None,
        problem_text: Some(text),
    })
}

/// ISR-LLM: domain and problem, refined with validator (and `verifier`) feedback.
pub fn translate_isr(
    translator: &Translator,
    domain: &TargetDomain,
    shots: &[Demonstration],
    query: &str,
    truth: Option<&str>,
    verifier: &mut dyn FnMut(&str, &LiftedTask) -> Result<(), String>,
) -> Result<BaselineTranslation, TranslateError> {
    crate::translator::check_text(query)?;
    let mut prompt = isr_prompt(domain, shots, query);
    let mut out = BaselineTranslation {
        attempts: Vec::new(),
        failure: None,
        task: None,
        domain_text: None,
        problem_text: None,
    };
    for round in 0..=ISR_ROUNDS {
        let answer = translator.ask(domain, &prompt, None, truth, BASELINE_MAX_TOKENS)?;
        let text = answer.completion.text.clone();
        let (failure, done) = if answer.overflow {
            (Some(overflow(&answer)), true)
        } else {
            match read_model(&text) {
                Ok((_model, dtext, task)) => {
                    let f = verifier(&dtext, &task)
                        .err()
                        .map(|m| Failure::new(OutcomeClass::PlanInvalid, m));
                    out.domain_text = Some(dtext);
                    out.problem_text = Some(
                        extract::domain_and_problem(&text)
                            .1
                            .map(|p| p.text().trim().to_string())
                            .unwrap_or_default(),
                    );
                    out.task = Some(task);
                    let done = f.is_none();
                    (f, done)
                }
                Err(f) => {
                    out.task = None;
                    (Some(f), false)
                }
            }
        };
        out.attempts.push(attempt_of(
            &answer,
            extract::region_text(&text, Form::Define),
            failure.clone(),
        ));
        out.failure = failure.clone();
        if done || round == ISR_ROUNDS {
            break;
        }
        let f = failure.expect("a round that is not done has a failure");
        let fb = match &f.position {
            Some(p) => format!("The validator reports: {} (at {p}).", f.message),
            None => format!("The validator reports: {}.", f.message),
        };
        prompt = prompt.with_feedback(&text, &fb);
    }
    if out.failure.is_some() {
        out.task = out.task.filter(|_| {
            out.failure
                .as_ref()
                .is_some_and(|f| f.class == OutcomeClass::PlanInvalid)
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use plahx_domains::Domain;

    #[test]
    fn the_predefined_domain_does_not_drift() {
        let d = TargetDomain::builtin(Domain::Blocks);
        let problems = vec![(
            "(define (problem p) (:domain blocks) (:objects a b - block) \
             (:init (ontable a) (ontable b) (clear a) (clear b) (handempty)) (:goal (on a b)))"
                .to_string(),
            vec!["(pick-up a)".to_string(), "(stack a b)".to_string()],
        )];
        let same = drift(&d, &d.pddl, &problems);
        assert_eq!((same.lost, same.drifted), (0, false));
        assert!(same.differences.is_empty(), "{:?}", same.differences);
        // Dropping `(clear ?y)` from stack's precondition keeps the plan valid, but changes
        // the schema: no drift by Θ, one structural difference.
        let weaker = d.pddl.replace(
            ":precondition (and (holding ?x) (clear ?y))",
            ":precondition (holding ?x)",
        );
        let w = drift(&d, &weaker, &problems);
        assert!(!w.drifted);
        assert_eq!(w.differences.len(), 1, "{:?}", w.differences);
        // Renaming a predicate loses every problem.
        let renamed = d.pddl.replace("handempty", "arm-empty");
        let r = drift(&d, &renamed, &problems);
        assert!(r.drifted && r.value == 1.0);
    }

    #[test]
    fn problems_are_read_with_positions() {
        let d = TargetDomain::builtin(Domain::Blocks);
        let out = "Here:\n(define (problem p) (:domain blocks)\n (:objects a - block)\n (:init (ontable a) (clear a) (handempty))\n (:goal (holding z)))";
        let f = read_problem(&d.model, out).unwrap_err();
        assert_eq!(f.class, OutcomeClass::SyntaxError);
        assert!(
            f.position.as_deref().unwrap().starts_with("completion:5:"),
            "{f:?}"
        );
    }
}
