//! Directed variation: growing subspaces on demand, and recombining plans.
//!
//! When a local search fails, the subspace lacks actions. The search's closest state (the
//! first of lowest h it evaluated, or s_I when even s_I was a dead end in the subspace) says
//! where it got stuck; the relaxed plan from that state over *all* actions names the actions
//! it would use next. Those not in the subspace are the member's `wanted` actions
//! ([`missing_actions`]); when the relaxed plans name none, the actions applicable in those
//! states that the subspace lacks are wanted instead (the relaxation then cannot see what
//! blocks the search, as in Hanoi, whose relaxed plans move each disc straight to its goal).
//! The offspring is the genome plus the wanted actions ([`grown`]) instead of a
//! uniform mutation: each failure adds what the relaxation says is missing, so a guided
//! genome converges to a subspace that holds a plan within a few generations.
//!
//! A member that found a plan keeps exactly that plan's non-critical actions as its genome
//! ([`plan_genome`]). Half the plan-holders (odd positions) then explore around their plan:
//! the offspring adds the actions applicable along the plan that the subspace it was found
//! in lacks ([`plan_neighbourhood`], [`around_plan`]), the one-step detours where a cheaper
//! plan must leave it. The other half recombine with another plan-holder: the union is a subspace
//! holding both plans (plan recombination). In both, A* under f_global can only return a plan
//! cheaper than the parents'.

use super::genome::ActionSpace;
use super::guidance::relaxed_plan_into;
use super::workspace::LocalWorkspace;

/// What a failed search's subspace lacks, ascending and distinct: the actions of the relaxed
/// plans from `states` (over every action of the task) that `subspace` (ascending) does not
/// hold; or, when those plans lie wholly inside the subspace, the actions applicable in
/// `states` that it does not hold (the relaxation then says nothing about what blocks the
/// search, and the missing successors are where it stopped). Empty when neither names one.
///
/// ```
/// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground, search::SearchTask};
/// use plahx_core::plahx::{missing_actions, LocalWorkspace};
/// # let d = SourceFile::new("d", "(define (domain d) (:predicates (p) (q) (r)) (:action a :parameters () :precondition (p) :effect (q)) (:action b :parameters () :precondition (q) :effect (r)))");
/// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:init (p)) (:goal (r)))");
/// let g = ground(&parse_task(&d, &p).unwrap().0);
/// let view = SearchTask::new(&g);
/// let mut all = LocalWorkspace::new(&view);
/// assert_eq!(missing_actions(&mut all, &[1], &[&view.initial_state()]), vec![0]); // a is missing
/// ```
pub fn missing_actions(
    all_actions: &mut LocalWorkspace,
    subspace: &[u32],
    states: &[&[u64]],
) -> Vec<u32> {
    let lacks = |a: &u32| subspace.binary_search(a).is_err();
    let (exploration, marks) = all_actions.exploration();
    let mut missing: Vec<u32> = Vec::new();
    for s in states {
        relaxed_plan_into(exploration, s, marks, &mut missing);
    }
    missing.retain(lacks);
    if missing.is_empty() {
        let (view, successors, buffer) = all_actions.successors();
        for s in states {
            successors.applicable(view, s, buffer);
            missing.extend(buffer.iter().filter(|a| lacks(a)));
        }
    }
    missing.sort_unstable();
    missing.dedup();
    missing
}

/// The plan's neighbourhood that `subspace` (ascending) lacks, ascending and distinct: the
/// actions applicable in the states the plan passes through (s_I included, the goal state
/// not) that the subspace does not hold. These are the one-step detours of the plan, where
/// a cheaper plan must leave it (plan neighbourhood graph search, Nakhost & Müller 2010,
/// restricted to actions instead of states).
///
/// ```
/// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground, search::SearchTask};
/// use plahx_core::plahx::{plan_neighbourhood, LocalWorkspace};
/// # let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) :effect (and (at ?y) (not (at ?x)))))");
/// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c) (:init (at a) (link a b) (link b c) (link b a)) (:goal (at c)))");
/// let g = ground(&parse_task(&d, &p).unwrap().0);
/// let go = |x: &str, y: &str| g.action_by_name(&format!("(go {x} {y})")).unwrap();
/// let plan = [go("a", "b"), go("b", "c")];
/// let mut used = plan.to_vec();
/// used.sort_unstable();
/// let view = SearchTask::new(&g);
/// let mut all = LocalWorkspace::new(&view);
/// assert_eq!(plan_neighbourhood(&mut all, &used, &plan), vec![go("b", "a")]); // the detour
/// ```
pub fn plan_neighbourhood(
    all_actions: &mut LocalWorkspace,
    subspace: &[u32],
    plan: &[u32],
) -> Vec<u32> {
    let (view, successors, buffer) = all_actions.successors();
    let mut state = view.initial_state();
    let mut next = state.clone();
    let mut out = Vec::new();
    for &a in plan {
        successors.applicable(view, &state, buffer);
        out.extend(buffer.iter().filter(|b| subspace.binary_search(b).is_err()));
        view.apply_into(a as usize, &state, &mut next);
        std::mem::swap(&mut state, &mut next);
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// A failed member's offspring: its genome plus the non-critical `wanted` actions it lacks.
/// Over max_len, the wanted actions stay and the genome's oldest entries go first.
///
/// ```
/// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
/// use plahx_core::plahx::{grown, ActionSpace};
/// # let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) :effect (and (at ?y) (not (at ?x)))))");
/// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c d e) (:init (at a) (link a b) (link b c) (link c d) (link d e) (link c b) (link d c)) (:goal (at e)))");
/// let g = ground(&parse_task(&d, &p).unwrap().0);
/// let space = ActionSpace::new(&g, 3);
/// let pool = &space.pool;
/// assert_eq!(grown(&space, &[pool[0]], &[pool[1]]), vec![pool[0], pool[1]]);
/// assert_eq!(grown(&space, &pool[0..3], &[pool[3]]).len(), 3); // l_max holds
/// ```
pub fn grown(space: &ActionSpace, genome: &[u32], wanted: &[u32]) -> Vec<u32> {
    let mut child: Vec<u32> = genome.to_vec();
    child.extend(additions(space, genome, wanted));
    if child.len() > space.max_len {
        let excess = child.len() - space.max_len;
        let drop = excess.min(genome.len());
        child.drain(0..drop);
        child.truncate(space.max_len);
    }
    child
}

/// A plan-holder's offspring that explores around its plan: the genome (the plan's actions)
/// plus the non-critical actions of the plan's neighbourhood ([`plan_neighbourhood`]) it
/// lacks. Over max_len the neighbourhood is cut, never the plan.
///
/// ```
/// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
/// use plahx_core::plahx::{around_plan, ActionSpace};
/// # let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) :effect (and (at ?y) (not (at ?x)))))");
/// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c d e) (:init (at a) (link a b) (link b c) (link c d) (link d e) (link c b) (link d c)) (:goal (at e)))");
/// let g = ground(&parse_task(&d, &p).unwrap().0);
/// let space = ActionSpace::new(&g, 3);
/// let pool = &space.pool;
/// assert_eq!(around_plan(&space, &pool[0..2], &[pool[2], pool[3]]), pool[0..3].to_vec());
/// ```
pub fn around_plan(space: &ActionSpace, genome: &[u32], neighbourhood: &[u32]) -> Vec<u32> {
    let mut child = genome.to_vec();
    let room = space.max_len.saturating_sub(genome.len());
    child.extend(additions(space, genome, neighbourhood).take(room));
    child
}

/// The actions of `wanted` a genome may gain: not critical (in every subspace already) and
/// not in `genome`.
fn additions<'a>(
    space: &'a ActionSpace,
    genome: &'a [u32],
    wanted: &'a [u32],
) -> impl Iterator<Item = u32> + 'a {
    wanted
        .iter()
        .copied()
        .filter(|&a| !space.is_critical(a) && !genome.contains(&a))
}

/// The genome that stands for a plan: its non-critical actions in plan order, without
/// repeats, padded from `fallback` (the genome that found it) up to min_len and cut to
/// max_len.
pub fn plan_genome(space: &ActionSpace, plan: &[u32], fallback: &[u32]) -> Vec<u32> {
    let mut genome: Vec<u32> = Vec::new();
    for &a in plan {
        if !space.is_critical(a) && !genome.contains(&a) {
            genome.push(a);
        }
    }
    for &a in fallback {
        if genome.len() >= space.min_len {
            break;
        }
        if !genome.contains(&a) {
            genome.push(a);
        }
    }
    genome.truncate(space.max_len);
    genome
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ground::ground;
    use crate::pddl::{parse_task, SourceFile};
    use crate::search::SearchTask;

    #[test]
    fn when_the_relaxation_names_nothing_missing_the_missing_successors_are_wanted() {
        // From {p}: the relaxed plan is {use, swap}; the subspace holds both, so the
        // relaxation has nothing to say. `detour` is applicable and missing.
        let d = SourceFile::new(
            "d",
            "(define (domain d) (:predicates (p) (q) (g) (z))
              (:action use :parameters () :precondition (and (p) (q)) :effect (g))
              (:action swap :parameters () :precondition (p) :effect (and (q) (not (p))))
              (:action detour :parameters () :precondition (p) :effect (z))
              (:action back :parameters () :precondition (z) :effect (p)))",
        );
        let p = SourceFile::new(
            "p",
            "(define (problem p) (:domain d) (:init (p)) (:goal (g)))",
        );
        let g = ground(&parse_task(&d, &p).unwrap().0);
        let id = |n: &str| g.action_by_name(n).unwrap();
        let mut subspace = vec![id("(use)"), id("(swap)")];
        subspace.sort_unstable();
        let view = SearchTask::new(&g);
        let mut all = LocalWorkspace::new(&view);
        let init = view.initial_state();
        assert_eq!(
            missing_actions(&mut all, &subspace, &[&init]),
            vec![id("(detour)")]
        );
        // With the relaxed plan's `swap` missing, the relaxation names it, and only it.
        assert_eq!(
            missing_actions(&mut all, &[id("(use)")], &[&init]),
            vec![id("(swap)")]
        );
    }
}
