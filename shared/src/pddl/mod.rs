//! The PDDL front end: text → s-expressions → syntax tree → checked lifted model.
//!
//! ```
//! use plahx_core::pddl::{parse_task, SourceFile};
//! let domain = SourceFile::new("d.pddl", "(define (domain d) (:requirements :strips) \
//!     (:predicates (p ?x) (q ?x)) \
//!     (:action a :parameters (?x) :precondition (p ?x) :effect (and (q ?x) (not (p ?x)))))");
//! let problem = SourceFile::new("p.pddl", "(define (problem p) (:domain d) (:objects o1) \
//!     (:init (p o1)) (:goal (q o1)))");
//! let (task, warnings) = parse_task(&domain, &problem).unwrap();
//! assert!(warnings.is_empty());
//! assert_eq!(task.objects.len(), 1);
//! assert_eq!(task.domain.schemas[0].name, "a");
//! ```

pub mod ast;
pub mod model;
mod parser;
pub mod sexpr;
mod source;

pub use model::{
    Arg, DomainModel, GroundAtom, LiftedAtom, LiftedTask, ObjectId, ObjectInfo, Parameter,
    PredicateId, PredicateSig, Schema, TypeId, TypeInfo,
};
pub use parser::{parse_abstraction_ast, parse_domain_ast, parse_problem_ast};
pub use source::{Diagnostic, Location, Severity, SourceFile, Span};

/// Parses and checks a domain.
pub fn parse_domain(src: &SourceFile) -> Result<(DomainModel, Vec<Diagnostic>), Diagnostic> {
    let ast = parse_domain_ast(src)?;
    let mut warnings = Vec::new();
    let model = DomainModel::from_ast(&ast, src, &mut warnings)?;
    Ok((model, warnings))
}

/// Parses and checks a domain and a problem for it.
pub fn parse_task(
    domain: &SourceFile,
    problem: &SourceFile,
) -> Result<(LiftedTask, Vec<Diagnostic>), Diagnostic> {
    let (model, mut warnings) = parse_domain(domain)?;
    let ast = parse_problem_ast(problem)?;
    let task = LiftedTask::from_ast(&model, &ast, problem, &mut warnings)?;
    Ok((task, warnings))
}

/// Reads both files from disk, then [`parse_task`].
pub fn load_task(
    domain: impl AsRef<std::path::Path>,
    problem: impl AsRef<std::path::Path>,
) -> Result<(LiftedTask, Vec<Diagnostic>), Diagnostic> {
    let d = SourceFile::read(domain)?;
    let p = SourceFile::read(problem)?;
    parse_task(&d, &p)
}

#[cfg(test)]
mod tests;
