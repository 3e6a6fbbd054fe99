//! The minimal abstraction Z = ⟨O, s_I, s_G⟩ of the paper's translation stage.
//!
//! Z is what the language model writes instead of a whole PDDL problem: the objects with
//! their types, the initial atoms, and the goal literals. Its text form is three PDDL
//! sections, so it costs few tokens and embeds into a problem verbatim:
//!
//! ```text
//! (:objects b1 b2 - block)
//! (:init (ontable b1) (ontable b2) (clear b1) (clear b2) (handempty))
//! (:goal (on b1 b2))
//! ```
//!
//! [`check`] reads a Z text against a predefined domain and returns the lifted task, with any
//! error located in the Z text itself (the paper's "formal guarantee" step).

use crate::pddl::{parse_abstraction_ast, Diagnostic, DomainModel, LiftedTask, SourceFile};
use serde::{Deserialize, Serialize};
use std::fmt;

/// An object with its type.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TypedObject {
    pub name: String,
    pub ty: String,
}

/// `(predicate arg …)`, possibly negated (goals only).
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Literal {
    pub positive: bool,
    pub predicate: String,
    pub args: Vec<String>,
}

impl Literal {
    pub fn atom(predicate: &str, args: &[&str]) -> Literal {
        Literal {
            positive: true,
            predicate: predicate.to_string(),
            args: args.iter().map(|a| a.to_string()).collect(),
        }
    }
}

impl fmt::Display for Literal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if !self.positive {
            f.write_str("(not ")?;
        }
        write!(f, "({}", self.predicate)?;
        for a in &self.args {
            write!(f, " {a}")?;
        }
        f.write_str(")")?;
        if !self.positive {
            f.write_str(")")?;
        }
        Ok(())
    }
}

/// Z = ⟨objects, initial atoms, goal literals⟩.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Abstraction {
    pub objects: Vec<TypedObject>,
    pub init: Vec<Literal>,
    pub goal: Vec<Literal>,
}

impl Abstraction {
    /// The Z of a checked task (domain constants are not repeated as objects).
    pub fn from_task(task: &LiftedTask) -> Abstraction {
        let n_constants = task.domain.constants.len();
        let lit = |positive: bool, a: &crate::pddl::GroundAtom| Literal {
            positive,
            predicate: task.domain.predicates[a.predicate as usize].name.clone(),
            args: a
                .args
                .iter()
                .map(|&o| task.objects[o as usize].name.clone())
                .collect(),
        };
        Abstraction {
            objects: task.objects[n_constants..]
                .iter()
                .map(|o| TypedObject {
                    name: o.name.clone(),
                    ty: task.domain.types[o.ty as usize].name.clone(),
                })
                .collect(),
            init: task.init.iter().map(|a| lit(true, a)).collect(),
            goal: task
                .goal_pos
                .iter()
                .map(|a| lit(true, a))
                .chain(task.goal_neg.iter().map(|a| lit(false, a)))
                .collect(),
        }
    }

    /// A complete PDDL problem file embedding this Z.
    ///
    /// ```
    /// use plahx_core::abstraction::{Abstraction, Literal, TypedObject};
    /// let z = Abstraction {
    ///     objects: vec![TypedObject { name: "b1".into(), ty: "block".into() }],
    ///     init: vec![Literal::atom("clear", &["b1"])],
    ///     goal: vec![Literal::atom("holding", &["b1"])],
    /// };
    /// let p = z.to_problem("blocks", "task-1");
    /// assert!(p.contains("(:domain blocks)") && p.contains("(:goal (and (holding b1)))"));
    /// ```
    pub fn to_problem(&self, domain: &str, problem: &str) -> String {
        let mut s = format!("(define (problem {problem})\n  (:domain {domain})\n");
        s.push_str(&format!("  {}\n", self.objects_section()));
        s.push_str("  (:init");
        for a in &self.init {
            s.push_str(&format!("\n    {a}"));
        }
        s.push_str(")\n  (:goal (and");
        for g in &self.goal {
            s.push_str(&format!(" {g}"));
        }
        s.push_str(")))\n");
        s
    }

    fn objects_section(&self) -> String {
        // Consecutive objects of one type share a `- type` suffix.
        let mut s = String::from("(:objects");
        let mut i = 0;
        while i < self.objects.len() {
            let ty = &self.objects[i].ty;
            while i < self.objects.len() && &self.objects[i].ty == ty {
                s.push(' ');
                s.push_str(&self.objects[i].name);
                i += 1;
            }
            s.push_str(&format!(" - {ty}"));
        }
        s.push(')');
        s
    }
}

impl fmt::Display for Abstraction {
    /// The Z text: three lines, `(:objects …)`, `(:init …)`, `(:goal …)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}", self.objects_section())?;
        f.write_str("(:init")?;
        for a in &self.init {
            write!(f, " {a}")?;
        }
        f.write_str(")\n(:goal")?;
        for g in &self.goal {
            write!(f, " {g}")?;
        }
        f.write_str(")\n")
    }
}

/// Reads a Z text against a domain: the embedded problem, checked, with errors located in Z.
///
/// ```
/// use plahx_core::{abstraction::check, pddl::{parse_domain, SourceFile}};
/// let d = SourceFile::new("d.pddl", "(define (domain d) (:requirements :typing) (:types block) \
///     (:predicates (clear ?x - block) (held ?x - block)) \
///     (:action grab :parameters (?x - block) :precondition (clear ?x) :effect (held ?x)))");
/// let domain = parse_domain(&d).unwrap().0;
/// let z = SourceFile::new("z.txt", "(:objects b1 - block)\n(:init (clear b1))\n(:goal (held b1))\n");
/// let (task, _) = check(&domain, &z).unwrap();
/// assert_eq!(task.goal_pos.len(), 1);
/// let bad = SourceFile::new("z.txt", "(:objects b1 - block)\n(:init (clear b2))\n(:goal (held b1))\n");
/// assert_eq!(check(&domain, &bad).unwrap_err().position(), "z.txt:2:15");
/// ```
pub fn check(
    domain: &DomainModel,
    z: &SourceFile,
) -> Result<(LiftedTask, Vec<Diagnostic>), Diagnostic> {
    let ast = parse_abstraction_ast(z, &domain.name)?;
    let mut warnings = Vec::new();
    let task = LiftedTask::from_ast(domain, &ast, z, &mut warnings)?;
    Ok((task, warnings))
}
