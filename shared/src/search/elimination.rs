//! Greedy action elimination (Nakhost & Müller 2010): removing the redundant steps of a
//! valid plan.
//!
//! Greedy searches (the anytime local search's first phase, the GBFS fallback) return plans
//! with detours: a block picked up and put straight back, a ball carried to the wrong room.
//! For each step i in order, the plan is re-simulated without it; every later step that is
//! then inapplicable is dropped too (the put-down that went with the removed pick-up). If the
//! goal still holds at the end, the whole removal set goes. Passes repeat until one removes
//! nothing. Each pass costs O(n²) applicability tests on packed states, negligible beside
//! the search that produced the plan, and the result is never longer or costlier than the
//! input (steps are only removed).

use super::SearchTask;

/// `plan` (action indices of `view`, which holds every action of its task) without its
/// redundant steps; the same plan when none is redundant or when it is not a valid plan.
///
/// ```
/// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
/// use plahx_core::search::{eliminate_redundant_actions, SearchTask};
/// # let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) :effect (and (at ?y) (not (at ?x)))))");
/// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c) (:init (at a) (link a b) (link b a) (link b c)) (:goal (at c)))");
/// let g = ground(&parse_task(&d, &p).unwrap().0);
/// let go = |x: &str, y: &str| g.action_by_name(&format!("(go {x} {y})")).unwrap();
/// let detour = [go("a", "b"), go("b", "a"), go("a", "b"), go("b", "c")];
/// let view = SearchTask::new(&g);
/// assert_eq!(eliminate_redundant_actions(&view, &detour), vec![go("a", "b"), go("b", "c")]);
/// ```
pub fn eliminate_redundant_actions(view: &SearchTask, plan: &[u32]) -> Vec<u32> {
    assert!(view.is_complete(), "plans index every action of the task");
    let init = view.initial_state();
    let mut state = init.clone();
    let mut next = init.clone();
    // Applies `a` to `state` if it is applicable there.
    let step = |state: &mut Vec<u64>, next: &mut Vec<u64>, a: u32| -> bool {
        let applicable = view.is_applicable(a as usize, state);
        if applicable {
            view.apply_into(a as usize, state, next);
            std::mem::swap(state, next);
        }
        applicable
    };
    for &a in plan {
        if !step(&mut state, &mut next, a) {
            return plan.to_vec();
        }
    }
    if !view.is_goal(&state) {
        return plan.to_vec();
    }
    let mut kept = plan.to_vec();
    let mut prefix = init.clone();
    let mut removed = vec![false; kept.len()];
    let mut dropped = Vec::new();
    loop {
        let mut changed = false;
        prefix.copy_from_slice(&init);
        removed.clear();
        removed.resize(kept.len(), false);
        for i in 0..kept.len() {
            if removed[i] {
                continue;
            }
            state.copy_from_slice(&prefix);
            dropped.clear();
            dropped.push(i);
            for (j, &a) in kept.iter().enumerate().skip(i + 1) {
                if !removed[j] && !step(&mut state, &mut next, a) {
                    dropped.push(j);
                }
            }
            if view.is_goal(&state) {
                for &j in &dropped {
                    removed[j] = true;
                }
                changed = true;
            } else {
                // Kept steps stay applicable: only removal sets that keep the rest valid go.
                step(&mut prefix, &mut next, kept[i]);
            }
        }
        if !changed {
            return kept;
        }
        let mut k = 0;
        kept.retain(|_| {
            k += 1;
            !removed[k - 1]
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ground::{ground, GroundTask};
    use crate::pddl::{parse_task, SourceFile};

    fn blocks() -> GroundTask {
        let d = SourceFile::new(
            "d",
            include_str!("../../../examples/planbench-blocksworld/domain.pddl"),
        );
        let p = SourceFile::new(
            "p",
            "(define (problem p) (:domain blocksworld-4ops) (:objects a b c) (:init (clear a) (clear b) (clear c) (ontable a) (ontable b) (ontable c) (handempty)) (:goal (on a b)))",
        );
        ground(&parse_task(&d, &p).unwrap().0)
    }

    #[test]
    fn a_pick_up_and_put_down_pair_goes_with_its_partner() {
        let g = blocks();
        let a = |n: &str| g.action_by_name(n).unwrap();
        let plan = [
            a("(pick-up c)"),
            a("(put-down c)"),
            a("(pick-up a)"),
            a("(stack a b)"),
        ];
        let short = eliminate_redundant_actions(&SearchTask::new(&g), &plan);
        assert_eq!(short, vec![a("(pick-up a)"), a("(stack a b)")]);
        assert!(g.is_goal(&g.simulate(&short).unwrap()));
    }

    #[test]
    fn a_plan_without_detours_and_an_invalid_plan_stay_as_they_are() {
        let g = blocks();
        let a = |n: &str| g.action_by_name(n).unwrap();
        let tight = [a("(pick-up a)"), a("(stack a b)")];
        let view = SearchTask::new(&g);
        assert_eq!(eliminate_redundant_actions(&view, &tight), tight.to_vec());
        let invalid = [a("(stack a b)")];
        assert_eq!(
            eliminate_redundant_actions(&view, &invalid),
            invalid.to_vec()
        );
    }
}
