//! Completing partial states with invariants, for the translation stage.
//!
//! A user describing a scene rarely says that the hand is empty or that the top block is
//! clear. A count-preserving invariant ([`Invariant::count_preserving`]) whose instance has no
//! true atom in a state keeps none forever, so an empty instance in an initial state is almost
//! always an omission. [`open_instances`] lists those instances with the atoms that could fill
//! them: the atoms not mutex with an atom already true (the state's atoms occupy the other
//! instances they belong to). One candidate left means the state determines the missing fact.
//!
//! Candidates respect the predicates' declared types. An untyped domain that encodes types as
//! static predicates gets candidates such as `(at crate0 crate1)` that its statics rule out;
//! filtering those is the caller's business.

use super::invariants::Invariant;
use crate::pddl::{GroundAtom, LiftedTask, ObjectId};
use rustc_hash::FxHashMap;

/// An empty instance of a count-preserving invariant (see the module header).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OpenInstance {
    /// Index into the invariant list passed to [`open_instances`].
    pub invariant: usize,
    /// The objects bound to the invariant's parameters.
    pub params: Vec<ObjectId>,
    /// The instance's atoms that are not mutex with a true atom of the state, in predicate
    /// and argument order.
    pub candidates: Vec<GroundAtom>,
}

/// Instances of count-preserving invariants with no true atom in `state` (see the module
/// header). Invariants with more than two parameters are skipped (their instances are many
/// and, in practice, never count-preserving).
///
/// ```
/// use plahx_core::pddl::{parse_task, SourceFile};
/// use plahx_core::ground::{invariants::{synthesize, DEFAULT_CANDIDATE_LIMIT}, completion::open_instances};
/// let d = SourceFile::new("d.pddl", "(define (domain blocks) (:requirements :strips :typing)
///   (:types block)
///   (:predicates (on ?x - block ?y - block) (ontable ?x - block) (clear ?x - block)
///                (handempty) (holding ?x - block))
///   (:action pick-up :parameters (?x - block)
///     :precondition (and (clear ?x) (ontable ?x) (handempty))
///     :effect (and (not (ontable ?x)) (not (clear ?x)) (not (handempty)) (holding ?x)))
///   (:action put-down :parameters (?x - block) :precondition (holding ?x)
///     :effect (and (not (holding ?x)) (clear ?x) (handempty) (ontable ?x)))
///   (:action stack :parameters (?x - block ?y - block)
///     :precondition (and (holding ?x) (clear ?y))
///     :effect (and (not (holding ?x)) (not (clear ?y)) (clear ?x) (handempty) (on ?x ?y)))
///   (:action unstack :parameters (?x - block ?y - block)
///     :precondition (and (on ?x ?y) (clear ?x) (handempty))
///     :effect (and (holding ?x) (clear ?y) (not (clear ?x)) (not (handempty)) (not (on ?x ?y)))))");
/// // "Block a is on block b, which is on the table": nothing about the hand or clear blocks.
/// let p = SourceFile::new("p.pddl", "(define (problem p) (:domain blocks)
///   (:objects a b - block) (:init (on a b) (ontable b)) (:goal (on b a)))");
/// let task = parse_task(&d, &p).unwrap().0;
/// let invariants = synthesize(&task.domain, DEFAULT_CANDIDATE_LIMIT).invariants;
/// let open = open_instances(&task, &invariants, &task.init);
/// let determined: Vec<String> = open
///     .iter()
///     .filter(|o| o.candidates.len() == 1)
///     .map(|o| task.atom_name(&o.candidates[0]))
///     .collect();
/// assert_eq!(determined, ["(handempty)", "(clear a)"]);
/// assert!(open.iter().all(|o| o.candidates.len() == 1));
/// ```
pub fn open_instances(
    task: &LiftedTask,
    invariants: &[Invariant],
    state: &[GroundAtom],
) -> Vec<OpenInstance> {
    // (invariant, parameters) → the true atom occupying that instance, or `None` when two
    // are true: the invariant then does not hold there (its instance in s_I is no mutex
    // group either) and says nothing about the other atoms.
    let mut occupied: FxHashMap<(usize, Vec<ObjectId>), Option<&GroundAtom>> = FxHashMap::default();
    for atom in state {
        for (i, inv) in invariants.iter().enumerate() {
            if let Some(part) = inv.part(atom.predicate) {
                occupied
                    .entry((i, part.instance(&atom.args, inv.params)))
                    .and_modify(|held| {
                        if *held != Some(atom) {
                            *held = None;
                        }
                    })
                    .or_insert(Some(atom));
            }
        }
    }
    let mutex_with_state = |atom: &GroundAtom| {
        invariants.iter().enumerate().any(|(i, inv)| {
            inv.part(atom.predicate).is_some_and(|part| {
                occupied
                    .get(&(i, part.instance(&atom.args, inv.params)))
                    .is_some_and(|held| held.is_some_and(|held| held != atom))
            })
        })
    };
    let mut out = Vec::new();
    for (i, inv) in invariants.iter().enumerate() {
        if !inv.count_preserving || inv.params > 2 {
            continue;
        }
        for params in bindings(task, inv) {
            if occupied.contains_key(&(i, params.clone())) {
                continue;
            }
            let atoms = instance_atoms(task, inv, &params);
            if atoms.is_empty() {
                continue;
            }
            out.push(OpenInstance {
                invariant: i,
                candidates: atoms.into_iter().filter(|a| !mutex_with_state(a)).collect(),
                params,
            });
        }
    }
    out
}

/// The declared types of a predicate's argument position.
fn position_types(task: &LiftedTask, predicate: u32, pos: usize) -> &[u32] {
    &task.domain.predicates[predicate as usize].params[pos]
}

/// Every binding of the invariant's parameters to objects that fit, in some part, the type of
/// the position the parameter takes there.
fn bindings(task: &LiftedTask, inv: &Invariant) -> Vec<Vec<ObjectId>> {
    let per_param: Vec<Vec<ObjectId>> = (0..inv.params)
        .map(|j| {
            let mut objs: Vec<ObjectId> = inv
                .parts
                .iter()
                .flat_map(|p| {
                    let pos = p.args.iter().position(|&x| x == Some(j)).expect("placed");
                    task.candidates(position_types(task, p.predicate, pos))
                })
                .collect();
            objs.sort_unstable();
            objs.dedup();
            objs
        })
        .collect();
    let mut out = vec![Vec::new()];
    for objs in &per_param {
        out = out
            .into_iter()
            .flat_map(|prefix| {
                objs.iter().map(move |&o| {
                    let mut v = prefix.clone();
                    v.push(o);
                    v
                })
            })
            .collect();
    }
    out
}

/// The well-typed atoms of one instance.
fn instance_atoms(task: &LiftedTask, inv: &Invariant, params: &[ObjectId]) -> Vec<GroundAtom> {
    let mut out = Vec::new();
    for part in &inv.parts {
        let fits =
            |pos: usize, o: ObjectId| task.fits(o, position_types(task, part.predicate, pos));
        let fixed: Option<Vec<ObjectId>> = part
            .args
            .iter()
            .enumerate()
            .map(|(pos, a)| match a {
                Some(j) => Some(params[*j as usize]).filter(|&o| fits(pos, o)),
                None => Some(ObjectId::MAX),
            })
            .collect();
        let Some(fixed) = fixed else {
            continue;
        };
        let mut atoms = vec![fixed];
        for counted in part.counted() {
            let objects = task.candidates(position_types(task, part.predicate, counted));
            atoms = atoms
                .into_iter()
                .flat_map(|args| {
                    objects.iter().map(move |&o| {
                        let mut args = args.clone();
                        args[counted] = o;
                        args
                    })
                })
                .collect();
        }
        out.extend(atoms.into_iter().map(|args| GroundAtom {
            predicate: part.predicate,
            args,
        }));
    }
    out
}
