//! The plan validator: simulates a plan on the *lifted* model.
//!
//! Each plan step is resolved against the domain's schemas and the problem's objects, its
//! preconditions are instantiated from the schema and tested on a set of ground atoms, and
//! its effects applied (deletes first, then adds, as PDDL prescribes). Nothing here reads the
//! grounder's output, so a grounding bug cannot make a wrong plan look valid.
//!
//! Input errors (a malformed line, an unknown action or object, a wrong number of arguments)
//! are [`Diagnostic`]s with the plan's line and column; VAL silently stops reading at a bad
//! line and crashes on a wrong arity. A step whose argument has the wrong type is an
//! inapplicable step, not an input error: the plan names a real action, just not a legal one.

use crate::pddl::{Arg, Diagnostic, GroundAtom, LiftedAtom, LiftedTask, ObjectId, SourceFile};
use crate::plan::{read_plan, PlanLine};
use rustc_hash::FxHashSet;
use serde::{Deserialize, Serialize};

/// A plan step resolved against the task.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlanStep {
    pub schema: usize,
    pub args: Vec<ObjectId>,
    /// 1-based line in the plan file (0 for plans built in memory).
    pub line: usize,
}

/// The validator's answer.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum Verdict {
    Valid {
        length: usize,
        cost: u64,
    },
    /// Step `step` (1-based) cannot be applied.
    InapplicableStep {
        step: usize,
        line: usize,
        action: String,
        unsatisfied: Vec<String>,
    },
    /// Every step applies but the final state misses these goal literals.
    GoalNotReached {
        unmet: Vec<String>,
    },
}

impl Verdict {
    pub fn is_valid(&self) -> bool {
        matches!(self, Verdict::Valid { .. })
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Verdict::Valid { length, cost } => write!(f, "plan valid: {length} steps, cost {cost}"),
            Verdict::InapplicableStep {
                step,
                line,
                action,
                unsatisfied,
            } => write!(
                f,
                "plan invalid: step {step} {action} (line {line}) is not applicable: {}",
                unsatisfied.join(", ")
            ),
            Verdict::GoalNotReached { unmet } => {
                write!(f, "plan invalid: goal not satisfied: {}", unmet.join(", "))
            }
        }
    }
}

/// Resolves plan lines to schema and object indices.
pub fn resolve(
    task: &LiftedTask,
    src: &SourceFile,
    lines: &[PlanLine],
) -> Result<Vec<PlanStep>, Diagnostic> {
    lines
        .iter()
        .map(|l| {
            let Some(schema) = task.domain.schema_id(&l.name) else {
                return Err(src.error(l.name_span, format!("unknown action `{}`", l.name)));
            };
            let s = &task.domain.schemas[schema];
            if s.params.len() != l.args.len() {
                return Err(src.error(
                    l.span,
                    format!(
                        "wrong number of arguments: `{}` takes {}, found {}",
                        s.name,
                        s.params.len(),
                        l.args.len()
                    ),
                ));
            }
            let args = l
                .args
                .iter()
                .zip(&l.arg_spans)
                .map(|(a, span)| {
                    task.object_id(a)
                        .ok_or_else(|| src.error(*span, format!("unknown object `{a}`")))
                })
                .collect::<Result<Vec<_>, _>>()?;
            Ok(PlanStep {
                schema,
                args,
                line: l.line,
            })
        })
        .collect()
}

/// Reads, resolves and validates a plan file's text.
///
/// ```
/// use plahx_core::{pddl::{parse_task, SourceFile}, validate::validate_text};
/// let d = SourceFile::new("d", "(define (domain d) (:predicates (p ?x) (q ?x)) \
///     (:action a :parameters (?x) :precondition (p ?x) :effect (and (q ?x) (not (p ?x)))))");
/// let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects o) (:init (p o)) (:goal (q o)))");
/// let task = parse_task(&d, &p).unwrap().0;
/// let ok = validate_text(&task, &SourceFile::new("ok.plan", "(a o)\n")).unwrap();
/// assert!(ok.is_valid());
/// let twice = validate_text(&task, &SourceFile::new("x.plan", "(a o)\n(a o)\n")).unwrap();
/// assert_eq!(twice.to_string(), "plan invalid: step 2 (a o) (line 2) is not applicable: (p o)");
/// let typo = validate_text(&task, &SourceFile::new("t.plan", "(b o)\n")).unwrap_err();
/// assert!(typo.to_string().contains("t.plan:1:2"));
/// ```
pub fn validate_text(task: &LiftedTask, plan: &SourceFile) -> Result<Verdict, Diagnostic> {
    let lines = read_plan(plan)?;
    let steps = resolve(task, plan, &lines)?;
    Ok(validate(task, &steps))
}

/// Validates resolved steps.
pub fn validate(task: &LiftedTask, steps: &[PlanStep]) -> Verdict {
    let mut state: FxHashSet<GroundAtom> = task.init.iter().cloned().collect();
    let mut cost = 0u64;
    for (i, step) in steps.iter().enumerate() {
        let s = &task.domain.schemas[step.schema];
        let inst = |a: &LiftedAtom| GroundAtom {
            predicate: a.predicate,
            args: a
                .args
                .iter()
                .map(|x| match *x {
                    Arg::Object(o) => o,
                    Arg::Param(p) => step.args[p as usize],
                })
                .collect(),
        };
        let value = |x: &Arg| match *x {
            Arg::Object(o) => o,
            Arg::Param(p) => step.args[p as usize],
        };
        let mut unsatisfied = Vec::new();
        for (k, (&o, p)) in step.args.iter().zip(&s.params).enumerate() {
            if !task.fits(o, &p.types) {
                unsatisfied.push(format!(
                    "argument {} `{}` is not of type `{}`",
                    k + 1,
                    task.objects[o as usize].name,
                    p.types
                        .iter()
                        .map(|&t| task.domain.types[t as usize].name.as_str())
                        .collect::<Vec<_>>()
                        .join(" or ")
                ));
            }
        }
        for a in &s.pre {
            let g = inst(a);
            if !state.contains(&g) {
                unsatisfied.push(task.atom_name(&g));
            }
        }
        for a in &s.pre_neg {
            let g = inst(a);
            if state.contains(&g) {
                unsatisfied.push(format!("(not {})", task.atom_name(&g)));
            }
        }
        for (x, y) in &s.equal {
            if value(x) != value(y) {
                unsatisfied.push(format!(
                    "(= {} {})",
                    task.objects[value(x) as usize].name,
                    task.objects[value(y) as usize].name
                ));
            }
        }
        for (x, y) in &s.not_equal {
            if value(x) == value(y) {
                unsatisfied.push(format!(
                    "(not (= {} {}))",
                    task.objects[value(x) as usize].name,
                    task.objects[value(y) as usize].name
                ));
            }
        }
        if !unsatisfied.is_empty() {
            return Verdict::InapplicableStep {
                step: i + 1,
                line: step.line,
                action: task.action_name(step.schema, &step.args),
                unsatisfied,
            };
        }
        for a in &s.del {
            state.remove(&inst(a));
        }
        for a in &s.add {
            state.insert(inst(a));
        }
        cost += 1;
    }
    let mut unmet: Vec<String> = task
        .goal_pos
        .iter()
        .filter(|g| !state.contains(g))
        .map(|g| task.atom_name(g))
        .collect();
    unmet.extend(
        task.goal_neg
            .iter()
            .filter(|g| state.contains(g))
            .map(|g| format!("(not {})", task.atom_name(g))),
    );
    if let Some(c) = &task.goal_contradiction {
        unmet.push(c.clone());
    }
    if unmet.is_empty() {
        Verdict::Valid {
            length: steps.len(),
            cost,
        }
    } else {
        Verdict::GoalNotReached { unmet }
    }
}

/// Validates a plan given as ground-action names such as `"(stack a b)"`, as the planner
/// produces them (used to check every plan before it is printed).
pub fn validate_names(task: &LiftedTask, names: &[String]) -> Result<Verdict, Diagnostic> {
    let text = names.join("\n");
    validate_text(task, &SourceFile::new("<plan>", text))
}
