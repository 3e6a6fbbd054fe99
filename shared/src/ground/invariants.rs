//! Lifted invariant synthesis: which sets of atoms hold at most one true atom in every
//! reachable state, found from the action schemas alone.
//!
//! The method is Helmert's (2009, "Concise finite-domain representations for PDDL planning
//! tasks", section 5), which Fast Downward's translator uses; this is our own implementation
//! of its published description, with a simpler but sound treatment of variable aliasing
//! (below).
//!
//! An [`Invariant`] has `k` parameters and a set of [`InvariantPart`]s, one per predicate. A
//! part places each invariant parameter at one argument position of its predicate; the
//! remaining positions, at most [`MAX_COUNTED`] of them, are *counted*. For every assignment θ
//! of objects to the parameters, the *instance* is the set of ground atoms of all parts whose
//! parameter positions hold θ (the counted positions ranging over every object). The claim: no
//! reachable state has two true atoms in one instance. Example (blocks): `{(holding *),
//! (handempty)}` with `k = 0` says the hand holds at most one block and then is not empty.
//!
//! Fast Downward's translator allows one counted position per part. Two are needed where an
//! object's place has a three-place form: in Grippers an item lies in a room, `(at ?o *)`, is
//! held, `(holding ?o)`, or stands in front of a door of a room, `(blocking ?o * *)`. Nothing in
//! the balance check below depends on how many positions are counted; the limit only keeps the
//! candidates few. An invariant without parameters keeps FD's one: with two, its one instance
//! spans every atom of a binary predicate (blocks: `(on * *) | (ontable *) | (holding *)`, whose
//! count never rises), which real states hold many of, so the initial state discards it, and
//! completing a partial state ([`super::completion`]) would read it as a mutex that is not.
//!
//! Synthesis is guess-and-check. The first guesses are one predicate each, with no or one
//! counted position. A guess is *balanced* when no action can raise an instance's count:
//! every add effect `a` of every schema either is a precondition (it was true already) or
//! comes with a delete effect `d` of the same instance that is a precondition (one true atom
//! leaves as one arrives); and no schema adds two atoms of one instance that were both false.
//! An unbalanced guess is refined by adding a part for one of the failing schema's deleted
//! preconditions, and checked again. The initial state then decides which instances hold: one
//! with two true atoms in `:init` is discarded (the grounder does that, see
//! [`super::mutex`]).
//!
//! Aliasing: two schema parameters may be bound to the same object. The checks reason about
//! the most general unifier of the equalities that would make a failure possible, and accept
//! only when every binding that satisfies them is harmless: the new atom is then a precondition,
//! or the two atoms coincide, or the precondition already contains two atoms of different
//! predicates in the instance (impossible in a state where the instance holds, the induction
//! hypothesis). Everything else is rejected, so a weaker reasoning here can miss invariants
//! but never claim a false one.

use crate::pddl::{Arg, DomainModel, LiftedAtom, PredicateId, Schema};
use rustc_hash::FxHashSet;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// One predicate of an invariant: where the invariant parameters sit among its arguments.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct InvariantPart {
    pub predicate: PredicateId,
    /// Per argument position: the invariant parameter it holds, or `None` at a counted
    /// position (at most [`MAX_COUNTED`] of them).
    pub args: Vec<Option<u32>>,
}

impl InvariantPart {
    /// The instance an atom of this part's predicate belongs to: its arguments at the
    /// positions of parameters `0..k`.
    pub fn instance<T: Copy>(&self, args: &[T], k: u32) -> Vec<T> {
        (0..k)
            .map(|j| {
                let pos = self
                    .args
                    .iter()
                    .position(|&x| x == Some(j))
                    .expect("every part places every parameter");
                args[pos]
            })
            .collect()
    }

    /// The counted positions, in order.
    pub fn counted(&self) -> impl Iterator<Item = usize> + '_ {
        self.args
            .iter()
            .enumerate()
            .filter_map(|(pos, a)| a.is_none().then_some(pos))
    }
}

/// A set of atoms of which at most one is true in every reachable state, for each binding of
/// the parameters (see the module header).
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Invariant {
    /// `k`, the number of parameters.
    pub params: u32,
    /// Sorted by predicate, one part per predicate.
    pub parts: Vec<InvariantPart>,
    /// No schema can lower an instance's count: each schema that deletes an atom of an
    /// instance also adds one of the same instance. An instance with exactly one true atom
    /// in the initial state then has exactly one in every reachable state.
    pub count_preserving: bool,
}

impl Invariant {
    /// The part of this predicate, if the invariant has one.
    pub fn part(&self, predicate: PredicateId) -> Option<&InvariantPart> {
        self.parts.iter().find(|p| p.predicate == predicate)
    }

    /// `(on * ?0) | (holding ?0) | (clear ?0)`: parameters as `?j`, counted positions `*`.
    pub fn describe(&self, domain: &DomainModel) -> String {
        let parts: Vec<String> = self
            .parts
            .iter()
            .map(|p| {
                let mut s = format!("({}", domain.predicates[p.predicate as usize].name);
                for a in &p.args {
                    match a {
                        Some(j) => s.push_str(&format!(" ?{j}")),
                        None => s.push_str(" *"),
                    }
                }
                s.push(')');
                s
            })
            .collect();
        parts.join(" | ")
    }

    /// A candidate in canonical form: parts sorted by predicate, parameters numbered in order
    /// of first appearance, so equal candidates compare equal.
    fn canonical(params: u32, mut parts: Vec<InvariantPart>) -> Invariant {
        parts.sort_by_key(|p| p.predicate);
        let mut rename = vec![u32::MAX; params as usize];
        let mut next = 0;
        for p in &mut parts {
            for a in p.args.iter_mut().flatten() {
                if rename[*a as usize] == u32::MAX {
                    rename[*a as usize] = next;
                    next += 1;
                }
                *a = rename[*a as usize];
            }
        }
        Invariant {
            params,
            parts,
            count_preserving: false,
        }
    }

    /// A single part with no counted position is one atom per instance: trivially true, and
    /// useless as a mutex.
    fn is_trivial(&self) -> bool {
        self.parts.len() == 1 && self.parts[0].counted().next().is_none()
    }
}

/// The outcome of [`synthesize`].
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Synthesis {
    /// Balanced, non-trivial invariants, in the deterministic order they were found.
    pub invariants: Vec<Invariant>,
    /// Candidates checked.
    pub candidates: usize,
    /// The candidate limit stopped the search: more invariants may exist.
    pub limit_reached: bool,
}

/// Counted positions a part may have (see the module header).
pub const MAX_COUNTED: usize = 2;

/// Candidates checked by [`synthesize`] before it stops (Fast Downward's default is 100 000
/// with a time limit; a count keeps the result independent of machine load).
pub const DEFAULT_CANDIDATE_LIMIT: usize = 100_000;

/// Finds the balanced invariants of a domain (see the module header).
///
/// ```
/// use plahx_core::pddl::{parse_domain, SourceFile};
/// use plahx_core::ground::invariants::{synthesize, DEFAULT_CANDIDATE_LIMIT};
/// let d = SourceFile::new("d.pddl", "(define (domain hand) (:requirements :strips)
///   (:predicates (free) (holding ?x) (on-table ?x))
///   (:action pick :parameters (?x) :precondition (and (free) (on-table ?x))
///     :effect (and (holding ?x) (not (free)) (not (on-table ?x))))
///   (:action drop :parameters (?x) :precondition (holding ?x)
///     :effect (and (free) (on-table ?x) (not (holding ?x)))))");
/// let domain = parse_domain(&d).unwrap().0;
/// let found = synthesize(&domain, DEFAULT_CANDIDATE_LIMIT);
/// let names: Vec<String> = found.invariants.iter().map(|i| i.describe(&domain)).collect();
/// assert!(names.contains(&"(free) | (holding *)".to_string()));
/// assert!(names.contains(&"(holding ?0) | (on-table ?0)".to_string()));
/// ```
pub fn synthesize(domain: &DomainModel, candidate_limit: usize) -> Synthesis {
    let schemas: Vec<Normalized> = domain.schemas.iter().filter_map(normalize).collect();
    let n_preds = domain.predicates.len();
    // Per predicate: the schemas that add it (the only ones that can raise a count).
    let mut adders: Vec<Vec<usize>> = vec![Vec::new(); n_preds];
    let mut fluent = vec![false; n_preds];
    for (si, s) in schemas.iter().enumerate() {
        for a in &s.add {
            if adders[a.predicate as usize].last() != Some(&si) {
                adders[a.predicate as usize].push(si);
            }
        }
        for a in s.add.iter().chain(&s.del) {
            fluent[a.predicate as usize] = true;
        }
    }
    let mut queue = VecDeque::new();
    let mut seen = FxHashSet::default();
    let mut enqueue = |inv: Invariant, queue: &mut VecDeque<Invariant>| {
        if seen.len() < candidate_limit && seen.insert(inv.clone()) {
            queue.push_back(inv);
        }
    };
    for inv in initial_candidates(domain, &fluent) {
        enqueue(inv, &mut queue);
    }
    let mut out = Synthesis::default();
    while let Some(mut inv) = queue.pop_front() {
        out.candidates += 1;
        match first_failure(&inv, &schemas, &adders) {
            None if !inv.is_trivial() => {
                inv.count_preserving = schemas.iter().all(|s| preserves_count(&inv, s));
                out.invariants.push(inv);
            }
            None | Some((_, Verdict::TooHeavy | Verdict::Balanced)) => {}
            Some((si, Verdict::Unbalanced(add))) => {
                for refined in refinements(&inv, &schemas[si], add) {
                    enqueue(refined, &mut queue);
                }
            }
        }
    }
    out.limit_reached = seen.len() >= candidate_limit;
    out
}

/// One candidate per fluent predicate with no counted position, and one per argument position
/// counted.
fn initial_candidates(domain: &DomainModel, fluent: &[bool]) -> Vec<Invariant> {
    let mut out = Vec::new();
    for (p, sig) in domain.predicates.iter().enumerate() {
        if !fluent[p] {
            continue;
        }
        let n = sig.params.len() as u32;
        let whole = (0..n).map(Some).collect();
        out.push(Invariant::canonical(n, vec![part(p as u32, whole)]));
        for counted in 0..n {
            let args = (0..n)
                .map(|i| match i.cmp(&counted) {
                    std::cmp::Ordering::Less => Some(i),
                    std::cmp::Ordering::Equal => None,
                    std::cmp::Ordering::Greater => Some(i - 1),
                })
                .collect();
            out.push(Invariant::canonical(n - 1, vec![part(p as u32, args)]));
        }
    }
    out
}

/// The first schema (by index) that may raise a count of `inv`, and how; `None` when `inv` is
/// balanced.
fn first_failure(
    inv: &Invariant,
    schemas: &[Normalized],
    adders: &[Vec<usize>],
) -> Option<(usize, Verdict)> {
    let mut threats: Vec<usize> = inv
        .parts
        .iter()
        .flat_map(|p| adders[p.predicate as usize].iter().copied())
        .collect();
    threats.sort_unstable();
    threats.dedup();
    threats.into_iter().find_map(|si| {
        let v = check_schema(inv, &schemas[si]);
        (v != Verdict::Balanced).then_some((si, v))
    })
}

fn part(predicate: PredicateId, args: Vec<Option<u32>>) -> InvariantPart {
    InvariantPart { predicate, args }
}

/// A schema with its `=` preconditions substituted away and deletes that are also adds
/// (never effective: PDDL applies deletes first) dropped.
struct Normalized {
    params: usize,
    pre: Vec<LiftedAtom>,
    pre_neg: Vec<LiftedAtom>,
    not_equal: Vec<(Arg, Arg)>,
    add: Vec<LiftedAtom>,
    del: Vec<LiftedAtom>,
}

/// `None` when the schema can never be applied (its equalities or literals contradict).
fn normalize(s: &Schema) -> Option<Normalized> {
    let mut eq = Unifier::new(s.params.len());
    for &(x, y) in &s.equal {
        if !eq.unify(x, y) {
            return None;
        }
    }
    let atoms = |v: &[LiftedAtom]| -> Vec<LiftedAtom> { v.iter().map(|a| eq.apply(a)).collect() };
    let add = atoms(&s.add);
    let mut del = atoms(&s.del);
    del.retain(|d| !add.contains(d));
    let n = Normalized {
        params: s.params.len(),
        pre: atoms(&s.pre),
        pre_neg: atoms(&s.pre_neg),
        not_equal: s
            .not_equal
            .iter()
            .map(|&(x, y)| (eq.find(x), eq.find(y)))
            .collect(),
        add,
        del,
    };
    Unifier::new(n.params).feasible(&n).then_some(n)
}

/// Equalities among a schema's parameters and constants: a union-find whose roots are
/// parameters or objects.
#[derive(Clone)]
struct Unifier {
    parent: Vec<Arg>,
}

impl Unifier {
    fn new(params: usize) -> Unifier {
        Unifier {
            parent: (0..params as u32).map(Arg::Param).collect(),
        }
    }

    fn find(&self, mut t: Arg) -> Arg {
        while let Arg::Param(p) = t {
            let up = self.parent[p as usize];
            if up == t {
                break;
            }
            t = up;
        }
        t
    }

    fn unify(&mut self, x: Arg, y: Arg) -> bool {
        let (x, y) = (self.find(x), self.find(y));
        match (x, y) {
            _ if x == y => true,
            (Arg::Object(_), Arg::Object(_)) => false,
            (Arg::Param(p), other) | (other, Arg::Param(p)) => {
                self.parent[p as usize] = other;
                true
            }
        }
    }

    fn unify_all(&mut self, xs: &[Arg], ys: &[Arg]) -> bool {
        xs.iter().zip(ys).all(|(&x, &y)| self.unify(x, y))
    }

    fn apply(&self, a: &LiftedAtom) -> LiftedAtom {
        LiftedAtom {
            predicate: a.predicate,
            args: a.args.iter().map(|&x| self.find(x)).collect(),
        }
    }

    /// No inequality is violated and no negative precondition equals a positive one.
    fn feasible(&self, s: &Normalized) -> bool {
        s.not_equal
            .iter()
            .all(|&(x, y)| self.find(x) != self.find(y))
            && !s.pre_neg.iter().any(|n| {
                let n = self.apply(n);
                s.pre.iter().any(|p| self.apply(p) == n)
            })
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Verdict {
    Balanced,
    /// The schema may add two atoms of one instance: no refinement helps.
    TooHeavy,
    /// This add effect (index into `add`) may raise an instance's count.
    Unbalanced(usize),
}

/// The instance terms of an atom whose predicate has a part in `inv`.
fn instance_of(inv: &Invariant, a: &LiftedAtom) -> Option<Vec<Arg>> {
    inv.part(a.predicate)
        .map(|p| p.instance(&a.args, inv.params))
}

fn check_schema(inv: &Invariant, s: &Normalized) -> Verdict {
    let adds: Vec<(usize, Vec<Arg>)> = s
        .add
        .iter()
        .enumerate()
        .filter_map(|(i, a)| instance_of(inv, a).map(|t| (i, t)))
        .collect();
    for (x, (i1, t1)) in adds.iter().enumerate() {
        for (i2, t2) in &adds[x + 1..] {
            if may_add_two(inv, s, (&s.add[*i1], t1), (&s.add[*i2], t2)) {
                return Verdict::TooHeavy;
            }
        }
    }
    for (i, theta) in &adds {
        let a = &s.add[*i];
        if s.pre.contains(a) {
            continue; // true before: adding it changes no count
        }
        let balanced = s.del.iter().any(|d| {
            s.pre.contains(d)
                && instance_of(inv, d).as_ref() == Some(theta)
                && !may_cancel(inv, s, a, theta, d)
        });
        if !balanced {
            return Verdict::Unbalanced(*i);
        }
    }
    Verdict::Balanced
}

/// Whether some binding makes `a1` and `a2` two different, previously false atoms of one
/// instance.
fn may_add_two(
    inv: &Invariant,
    s: &Normalized,
    (a1, t1): (&LiftedAtom, &[Arg]),
    (a2, t2): (&LiftedAtom, &[Arg]),
) -> bool {
    let mut mgu = Unifier::new(s.params);
    if !mgu.unify_all(t1, t2) || !mgu.feasible(s) {
        return false;
    }
    let (b1, b2) = (mgu.apply(a1), mgu.apply(a2));
    !(b1 == b2 || in_pre(&mgu, s, &b1) || in_pre(&mgu, s, &b2) || pre_overfull(inv, s, &mgu, t1))
}

/// Whether some binding under which `a` is new also re-adds the balancing delete `d`
/// (deletes come first, so `d` would stay true beside `a`).
fn may_cancel(
    inv: &Invariant,
    s: &Normalized,
    a: &LiftedAtom,
    theta: &[Arg],
    d: &LiftedAtom,
) -> bool {
    s.add
        .iter()
        .filter(|x| x.predicate == d.predicate)
        .any(|other| {
            let mut mgu = Unifier::new(s.params);
            if !mgu.unify_all(&d.args, &other.args) || !mgu.feasible(s) {
                return false;
            }
            let a = mgu.apply(a);
            !(a == mgu.apply(d) || in_pre(&mgu, s, &a) || pre_overfull(inv, s, &mgu, theta))
        })
}

fn in_pre(mgu: &Unifier, s: &Normalized, a: &LiftedAtom) -> bool {
    s.pre.iter().any(|p| mgu.apply(p) == *a)
}

/// Whether, under `mgu`, the precondition holds two atoms of the instance `theta` that no
/// further binding can make equal (different predicates): then no state where the instance
/// holds at most one true atom satisfies it.
fn pre_overfull(inv: &Invariant, s: &Normalized, mgu: &Unifier, theta: &[Arg]) -> bool {
    let theta: Vec<Arg> = theta.iter().map(|&t| mgu.find(t)).collect();
    let mut first: Option<PredicateId> = None;
    for p in &s.pre {
        let Some(t) = instance_of(inv, &mgu.apply(p)) else {
            continue;
        };
        if t == theta {
            match first {
                None => first = Some(p.predicate),
                Some(q) if q != p.predicate => return true,
                Some(_) => {}
            }
        }
    }
    false
}

/// New candidates for an unbalanced add effect: the invariant plus a part for one of the
/// schema's deleted preconditions, placed so that it shares the add effect's instance.
fn refinements(inv: &Invariant, s: &Normalized, add: usize) -> Vec<Invariant> {
    let theta = instance_of(inv, &s.add[add]).expect("unbalanced adds belong to the invariant");
    let mut out = Vec::new();
    for d in &s.del {
        if inv.part(d.predicate).is_some() || !s.pre.contains(d) {
            continue;
        }
        let params = inv.params as usize;
        let max_counted = if params == 0 { 1 } else { MAX_COUNTED };
        if d.args.len() < params || d.args.len() - params > max_counted {
            continue;
        }
        let mut args = vec![None; d.args.len()];
        place(&theta, d, 0, &mut args, &mut |args| {
            let mut parts = inv.parts.clone();
            parts.push(part(d.predicate, args.to_vec()));
            out.push(Invariant::canonical(inv.params, parts));
        });
    }
    out
}

/// Assigns parameters `j..` of the instance to distinct positions of `d` holding the same
/// term, calling `emit` for every complete assignment.
fn place(
    theta: &[Arg],
    d: &LiftedAtom,
    j: usize,
    args: &mut Vec<Option<u32>>,
    emit: &mut dyn FnMut(&[Option<u32>]),
) {
    if j == theta.len() {
        emit(args);
        return;
    }
    for pos in 0..d.args.len() {
        if args[pos].is_none() && d.args[pos] == theta[j] {
            args[pos] = Some(j as u32);
            place(theta, d, j + 1, args, emit);
            args[pos] = None;
        }
    }
}

/// Whether every delete of an instance's atom comes with an add in the same instance.
fn preserves_count(inv: &Invariant, s: &Normalized) -> bool {
    s.del.iter().all(|d| match instance_of(inv, d) {
        None => true,
        Some(theta) => s
            .add
            .iter()
            .any(|a| instance_of(inv, a).as_ref() == Some(&theta)),
    })
}
