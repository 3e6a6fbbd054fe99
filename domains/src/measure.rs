//! The numbers the paper's table reports for a task: optimal plan length, |S| and |A|.
//!
//! - *Optimal length*: A* with hmax (admissible; the core's A* reopens nodes), so the plan is
//!   optimal; the core validates it on the lifted model before returning it.
//! - *|S|*, "the number of ground atoms": every instantiation of every predicate with objects
//!   of the declared types ([`atom_count`]). It counts static atoms that are false too, as the
//!   state representation does; the grounder's smaller figures (reachable fluent facts, true
//!   static atoms) are kept beside it.
//! - *|A|*: the ground actions the core's grounder keeps (relaxed-reachable, de-duplicated,
//!   no-ops and actions with mutex preconditions dropped).

use crate::Domain;
use plahx_core::ground::ground;
use plahx_core::heuristic::HeuristicKind;
use plahx_core::pddl::{parse_problem_ast, Diagnostic, LiftedTask, SourceFile};
use plahx_core::planner::{search_and_validate, Algorithm, Status};
use plahx_core::search::{Limits, SearchOptions};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The measured size and optimal solution of one task.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Measures {
    /// An optimal plan, as ground action names.
    pub optimal_plan: Vec<String>,
    /// Its length.
    pub optimal_length: usize,
    /// |S|: type-consistent ground atoms of every predicate.
    pub atoms: usize,
    /// Relaxed-reachable fluent facts (the grounder's |F|).
    pub fluents: usize,
    /// True atoms of static predicates.
    pub static_atoms: usize,
    /// |A|: ground actions.
    pub ground_actions: usize,
    /// Nodes the optimal search expanded.
    pub expanded: u64,
}

/// Reads a problem against one of the benchmark domains.
///
/// ```
/// use plahx_core::pddl::SourceFile;
/// use plahx_domains::{measure::task_of, Domain};
/// let p = SourceFile::new("p.pddl", "(define (problem p) (:domain blocks) (:objects a b - block) \
///     (:init (ontable a) (ontable b) (clear a) (clear b) (handempty)) (:goal (on a b)))");
/// assert_eq!(task_of(Domain::Blocks, &p).unwrap().objects.len(), 2);
/// ```
pub fn task_of(domain: Domain, problem: &SourceFile) -> Result<LiftedTask, Diagnostic> {
    let ast = parse_problem_ast(problem)?;
    LiftedTask::from_ast(domain.model(), &ast, problem, &mut Vec::new())
}

/// |S|: for each predicate, the product over its parameters of the number of objects that fit
/// the parameter's type, summed.
///
/// ```
/// use plahx_core::pddl::SourceFile;
/// use plahx_domains::{measure::{atom_count, task_of}, Domain};
/// let p = SourceFile::new("p.pddl", "(define (problem p) (:domain blocks) (:objects a b c - block) \
///     (:init (ontable a) (ontable b) (ontable c) (clear a) (clear b) (clear c) (handempty)) (:goal (on a b)))");
/// // on 9 + ontable 3 + clear 3 + holding 3 + handempty 1
/// assert_eq!(atom_count(&task_of(Domain::Blocks, &p).unwrap()), 19);
/// ```
pub fn atom_count(task: &LiftedTask) -> usize {
    task.domain
        .predicates
        .iter()
        .map(|p| {
            p.params
                .iter()
                .map(|types| task.candidates(types).len())
                .product::<usize>()
        })
        .sum()
}

/// Grounds and solves optimally; `max_expansions` bounds the search.
pub fn measure(task: &LiftedTask, max_expansions: Option<u64>) -> Result<Measures, String> {
    let started = Instant::now();
    let g = ground(task);
    let options = SearchOptions {
        limits: Limits {
            expansions: max_expansions,
            ..Limits::default()
        },
        ..SearchOptions::default()
    };
    let r = search_and_validate(
        task,
        &g,
        Algorithm::Astar,
        HeuristicKind::Max,
        &options,
        started,
    );
    match r.status {
        Status::Solved => Ok(Measures {
            optimal_length: r.plan.len(),
            optimal_plan: r.plan,
            atoms: atom_count(task),
            fluents: g.stats.facts,
            static_atoms: g.stats.static_atoms,
            ground_actions: g.stats.actions,
            expanded: r.expanded,
        }),
        Status::Unsolvable => Err(format!(
            "the task is unsolvable: {}",
            r.reason.unwrap_or_else(|| "no plan exists".into())
        )),
        Status::Limit => Err(format!(
            "the optimal search reached its limit of {} expansions",
            max_expansions.unwrap_or(0)
        )),
        other => Err(format!(
            "the optimal search failed ({other:?}): {}",
            r.reason.unwrap_or_default()
        )),
    }
}
