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

use super::registry::{clear, holds, pack, set, words_for};
use crate::ground::{GroundAction, GroundTask};

/// `plan` (action indices) without its redundant steps; the same plan when none is
/// redundant or when it is not a valid plan of `task`.
///
/// ```
/// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
/// use plahx_core::search::eliminate_redundant_actions;
/// # let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) :effect (and (at ?y) (not (at ?x)))))");
/// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c) (:init (at a) (link a b) (link b a) (link b c)) (:goal (at c)))");
/// let g = ground(&parse_task(&d, &p).unwrap().0);
/// let go = |x: &str, y: &str| g.action_by_name(&format!("(go {x} {y})")).unwrap();
/// let detour = [go("a", "b"), go("b", "a"), go("a", "b"), go("b", "c")];
/// assert_eq!(eliminate_redundant_actions(&g, &detour), vec![go("a", "b"), go("b", "c")]);
/// ```
pub fn eliminate_redundant_actions(task: &GroundTask, plan: &[u32]) -> Vec<u32> {
    let words = words_for(task.facts.len());
    let mut prefix = pack(&task.init, words);
    for &a in plan {
        let action = &task.actions[a as usize];
        if !applicable(action, &prefix) {
            return plan.to_vec();
        }
        apply(action, &mut prefix);
    }
    if !reaches_goal(task, &prefix) {
        return plan.to_vec();
    }
    let mut kept = plan.to_vec();
    let mut trial = vec![0u64; words];
    let mut removed = vec![false; kept.len()];
    let mut dropped = Vec::new();
    loop {
        let mut changed = false;
        prefix.copy_from_slice(&pack(&task.init, words));
        removed.clear();
        removed.resize(kept.len(), false);
        for i in 0..kept.len() {
            if removed[i] {
                continue;
            }
            trial.copy_from_slice(&prefix);
            dropped.clear();
            dropped.push(i);
            for (j, &a) in kept.iter().enumerate().skip(i + 1) {
                if removed[j] {
                    continue;
                }
                let action = &task.actions[a as usize];
                if applicable(action, &trial) {
                    apply(action, &mut trial);
                } else {
                    dropped.push(j);
                }
            }
            if reaches_goal(task, &trial) {
                for &j in &dropped {
                    removed[j] = true;
                }
                changed = true;
            } else {
                // Kept steps stay applicable: only removal sets that keep the rest valid go.
                apply(&task.actions[kept[i] as usize], &mut prefix);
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

fn applicable(a: &GroundAction, state: &[u64]) -> bool {
    a.pre.iter().all(|&f| holds(state, f)) && a.pre_neg.iter().all(|&f| !holds(state, f))
}

fn apply(a: &GroundAction, state: &mut [u64]) {
    for &f in &a.del {
        clear(state, f);
    }
    for &f in &a.add {
        set(state, f);
    }
}

fn reaches_goal(task: &GroundTask, state: &[u64]) -> bool {
    task.unsolvable.is_none()
        && task.goal.iter().all(|&f| holds(state, f))
        && task.goal_neg.iter().all(|&f| !holds(state, f))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ground::ground;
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
        let short = eliminate_redundant_actions(&g, &plan);
        assert_eq!(short, vec![a("(pick-up a)"), a("(stack a b)")]);
        assert!(g.is_goal(&g.simulate(&short).unwrap()));
    }

    #[test]
    fn a_plan_without_detours_and_an_invalid_plan_stay_as_they_are() {
        let g = blocks();
        let a = |n: &str| g.action_by_name(n).unwrap();
        let tight = [a("(pick-up a)"), a("(stack a b)")];
        assert_eq!(eliminate_redundant_actions(&g, &tight), tight.to_vec());
        let invalid = [a("(stack a b)")];
        assert_eq!(eliminate_redundant_actions(&g, &invalid), invalid.to_vec());
    }
}
