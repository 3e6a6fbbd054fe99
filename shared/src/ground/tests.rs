//! Mutex pruning: known mutexes prune known operators, the groups are the expected ones, and,
//! on every small domain below, an exhaustive search of the unpruned task confirms each claim:
//! every reachable state satisfies every group, no pruned action is ever applicable, and the
//! optimal plan length is unchanged.

use super::*;
use crate::pddl::{parse_task, GroundAtom, SourceFile};
use std::collections::{HashMap, HashSet, VecDeque};

/// Blocks world, 4 operators, written for these tests.
const BLOCKS: &str = "(define (domain blocks) (:requirements :strips :typing) (:types block)
  (:predicates (on ?x - block ?y - block) (ontable ?x - block) (clear ?x - block)
               (handempty) (holding ?x - block))
  (:action pick-up :parameters (?x - block) :precondition (and (clear ?x) (ontable ?x) (handempty))
    :effect (and (not (ontable ?x)) (not (clear ?x)) (not (handempty)) (holding ?x)))
  (:action put-down :parameters (?x - block) :precondition (holding ?x)
    :effect (and (not (holding ?x)) (clear ?x) (handempty) (ontable ?x)))
  (:action stack :parameters (?x - block ?y - block) :precondition (and (holding ?x) (clear ?y))
    :effect (and (not (holding ?x)) (not (clear ?y)) (clear ?x) (handempty) (on ?x ?y)))
  (:action unstack :parameters (?x - block ?y - block)
    :precondition (and (on ?x ?y) (clear ?x) (handempty))
    :effect (and (holding ?x) (clear ?y) (not (clear ?x)) (not (handempty)) (not (on ?x ?y)))))";

const BLOCKS3: &str = "(define (problem b3) (:domain blocks) (:objects a b c - block)
  (:init (clear a) (on a b) (on b c) (ontable c) (handempty))
  (:goal (and (on c b) (on b a))))";

/// Hanoi with rods as places. As in the IPC files, `(smaller d1 d1)` holds, so `(on d1 d1)` is
/// relaxed-reachable, and `(move d1 d1 ?to)` needs `(on d1 d1)` and `(clear d1)`: mutex.
const HANOI: &str = "(define (domain hanoi) (:requirements :strips)
  (:predicates (clear ?x) (on ?x ?y) (smaller ?x ?y))
  (:action move :parameters (?disc ?from ?to)
    :precondition (and (smaller ?to ?disc) (on ?disc ?from) (clear ?disc) (clear ?to))
    :effect (and (clear ?from) (on ?disc ?to) (not (on ?disc ?from)) (not (clear ?to)))))";

const HANOI3: &str = "(define (problem h3) (:domain hanoi) (:objects p1 p2 p3 d1 d2 d3)
  (:init (smaller p1 d1) (smaller p1 d2) (smaller p1 d3) (smaller p2 d1) (smaller p2 d2)
         (smaller p2 d3) (smaller p3 d1) (smaller p3 d2) (smaller p3 d3) (smaller d2 d1)
         (smaller d3 d1) (smaller d3 d2) (smaller d1 d1) (clear p2) (clear p3) (clear d1) (on d3 p1)
         (on d2 d3) (on d1 d2))
  (:goal (and (on d3 p3) (on d2 d3) (on d1 d2))))";

/// Two grippers, untyped, as in the IPC: nothing to prune.
const GRIPPER: &str = "(define (domain gripper) (:requirements :strips)
  (:predicates (room ?r) (ball ?b) (gripper ?g) (at-robby ?r) (at ?b ?r) (free ?g) (carry ?o ?g))
  (:action move :parameters (?from ?to) :precondition (and (room ?from) (room ?to) (at-robby ?from))
    :effect (and (at-robby ?to) (not (at-robby ?from))))
  (:action pick :parameters (?obj ?room ?gripper)
    :precondition (and (ball ?obj) (room ?room) (gripper ?gripper) (at ?obj ?room) (at-robby ?room) (free ?gripper))
    :effect (and (carry ?obj ?gripper) (not (at ?obj ?room)) (not (free ?gripper))))
  (:action drop :parameters (?obj ?room ?gripper)
    :precondition (and (ball ?obj) (room ?room) (gripper ?gripper) (carry ?obj ?gripper) (at-robby ?room))
    :effect (and (at ?obj ?room) (free ?gripper) (not (carry ?obj ?gripper)))))";

const GRIPPER2: &str = "(define (problem g2) (:domain gripper) (:objects ra rb l r b1 b2)
  (:init (room ra) (room rb) (gripper l) (gripper r) (ball b1) (ball b2) (at-robby ra)
         (free l) (free r) (at b1 ra) (at b2 ra))
  (:goal (and (at b1 rb) (at b2 rb))))";

/// A trap for a careless balance check: `(swap o o)` deletes `(p o)` and adds it back (the add
/// wins), so `(q o)` becomes true beside `(p o)`: `{(p *), (q *)}` is *not* an invariant.
const CANCEL: &str = "(define (domain cancel) (:requirements :strips)
  (:predicates (p ?x) (q ?x) (r ?x))
  (:action swap :parameters (?x ?y) :precondition (and (p ?x) (p ?y))
    :effect (and (not (p ?x)) (p ?y) (q ?x)))
  (:action both :parameters (?x) :precondition (and (p ?x) (q ?x)) :effect (r ?x)))";

const CANCEL1: &str = "(define (problem c1) (:domain cancel) (:objects o1 o2)
  (:init (p o1)) (:goal (r o1)))";

/// A hand that can also destroy what it holds: `{(empty), (holding *)}` is at most one, not
/// exactly one. `split` adds two atoms of `{(whole ?0), (left ?0), (right ?0)}`, which
/// therefore must not be claimed.
const HAND: &str = "(define (domain hand) (:requirements :strips)
  (:predicates (empty) (holding ?x) (lies ?x) (whole ?x) (left ?x) (right ?x) (gone ?x))
  (:action take :parameters (?x) :precondition (and (empty) (lies ?x))
    :effect (and (holding ?x) (not (empty)) (not (lies ?x))))
  (:action put :parameters (?x) :precondition (holding ?x)
    :effect (and (empty) (lies ?x) (not (holding ?x))))
  (:action destroy :parameters (?x) :precondition (holding ?x)
    :effect (and (gone ?x) (not (holding ?x))))
  (:action split :parameters (?x) :precondition (and (whole ?x) (lies ?x))
    :effect (and (left ?x) (right ?x) (not (whole ?x))))
  (:action glue :parameters (?x) :precondition (and (left ?x) (right ?x) (holding ?x))
    :effect (and (whole ?x) (not (left ?x)) (not (right ?x)))))";

const HAND2: &str = "(define (problem h2) (:domain hand) (:objects a b)
  (:init (empty) (lies a) (lies b) (whole a) (whole b))
  (:goal (and (gone a) (left b))))";

/// Grippers' item places: a room, the hand, or in front of a door of a room (three places).
const DOORWAY: &str = "(define (domain doorway) (:requirements :strips :typing)
  (:types room door item)
  (:predicates (at ?o - item ?r - room) (blocking ?o - item ?d - door ?r - room)
               (unblocked ?d - door) (holding ?o - item) (handempty))
  (:action pick-up :parameters (?o - item ?r - room)
    :precondition (and (at ?o ?r) (handempty))
    :effect (and (holding ?o) (not (at ?o ?r)) (not (handempty))))
  (:action pick-up-blocker :parameters (?o - item ?d - door ?r - room)
    :precondition (and (blocking ?o ?d ?r) (handempty))
    :effect (and (holding ?o) (unblocked ?d) (not (blocking ?o ?d ?r)) (not (handempty))))
  (:action drop :parameters (?o - item ?r - room)
    :precondition (holding ?o)
    :effect (and (at ?o ?r) (handempty) (not (holding ?o)))))";

const DOORWAY2: &str = "(define (problem w2) (:domain doorway)
  (:objects r1 r2 - room d - door ball box - item)
  (:init (handempty) (at ball r1) (blocking box d r2))
  (:goal (and (at box r1) (at ball r2))))";

/// Typed logistics: a truck moves only between places of its city.
const LOGISTICS: &str = "(define (domain logistics) (:requirements :strips :typing)
  (:types truck package place)
  (:predicates (at ?x - (either truck package) ?p - place) (in ?x - package ?t - truck)
               (road ?a ?b - place))
  (:action drive :parameters (?t - truck ?a ?b - place) :precondition (and (at ?t ?a) (road ?a ?b))
    :effect (and (at ?t ?b) (not (at ?t ?a))))
  (:action load :parameters (?x - package ?t - truck ?p - place) :precondition (and (at ?t ?p) (at ?x ?p))
    :effect (and (in ?x ?t) (not (at ?x ?p))))
  (:action unload :parameters (?x - package ?t - truck ?p - place) :precondition (and (at ?t ?p) (in ?x ?t))
    :effect (and (at ?x ?p) (not (in ?x ?t)))))";

const LOGISTICS2: &str = "(define (problem l2) (:domain logistics)
  (:objects t1 t2 - truck x y - package a b c - place)
  (:init (at t1 a) (at t2 c) (at x a) (at y c) (road a b) (road b a) (road b c) (road c b) (road a a))
  (:goal (and (at x c) (at y a))))";

/// Depot in small: a crate's place is its support's place, a relation no mutex group states
/// but h² finds.
const DEPOT: &str = "(define (domain depot) (:requirements :strips :typing)
  (:types place locatable - object hoist truck surface - locatable crate pallet - surface)
  (:predicates (at ?x - locatable ?p - place) (on ?c - crate ?s - surface) (in ?c - crate ?t - truck)
               (lifting ?h - hoist ?c - crate) (available ?h - hoist) (clear ?s - surface))
  (:action drive :parameters (?t - truck ?a ?b - place) :precondition (at ?t ?a)
    :effect (and (at ?t ?b) (not (at ?t ?a))))
  (:action lift :parameters (?h - hoist ?c - crate ?s - surface ?p - place)
    :precondition (and (at ?h ?p) (available ?h) (at ?c ?p) (on ?c ?s) (clear ?c))
    :effect (and (lifting ?h ?c) (clear ?s) (not (at ?c ?p)) (not (clear ?c)) (not (available ?h))
                 (not (on ?c ?s))))
  (:action drop :parameters (?h - hoist ?c - crate ?s - surface ?p - place)
    :precondition (and (at ?h ?p) (at ?s ?p) (clear ?s) (lifting ?h ?c))
    :effect (and (available ?h) (at ?c ?p) (clear ?c) (on ?c ?s) (not (lifting ?h ?c)) (not (clear ?s))))
  (:action load :parameters (?h - hoist ?c - crate ?t - truck ?p - place)
    :precondition (and (at ?h ?p) (at ?t ?p) (lifting ?h ?c))
    :effect (and (in ?c ?t) (available ?h) (not (lifting ?h ?c))))
  (:action unload :parameters (?h - hoist ?c - crate ?t - truck ?p - place)
    :precondition (and (at ?h ?p) (at ?t ?p) (available ?h) (in ?c ?t))
    :effect (and (lifting ?h ?c) (not (in ?c ?t)) (not (available ?h)))))";

const DEPOT1: &str = "(define (problem d1) (:domain depot)
  (:objects a b - place t - truck ha hb - hoist qa qb - pallet c - crate)
  (:init (at t a) (at ha a) (at hb b) (at qa a) (at qb b) (available ha) (available hb)
         (at c a) (on c qa) (clear c) (clear qb))
  (:goal (and (on c qb))))";

fn lifted(domain: &str, problem: &str) -> LiftedTask {
    parse_task(
        &SourceFile::new("d", domain),
        &SourceFile::new("p", problem),
    )
    .unwrap()
    .0
}

fn off() -> GroundOptions {
    GroundOptions {
        mutex_pruning: false,
        ..GroundOptions::default()
    }
}

fn names(task: &GroundTask, facts: &[u32]) -> Vec<String> {
    facts
        .iter()
        .map(|&f| task.facts[f as usize].clone())
        .collect()
}

/// Every state reachable from the initial state, by breadth-first search, with its distance;
/// states are sorted fact lists.
fn reachable(task: &GroundTask) -> HashMap<Vec<u32>, u32> {
    let applicable = |s: &[u32], a: &GroundAction| {
        a.pre.iter().all(|f| s.binary_search(f).is_ok())
            && a.pre_neg.iter().all(|f| s.binary_search(f).is_err())
    };
    let mut dist = HashMap::from([(task.init.clone(), 0)]);
    let mut queue = VecDeque::from([task.init.clone()]);
    while let Some(s) = queue.pop_front() {
        let d = dist[&s];
        for a in task.actions.iter().filter(|a| applicable(&s, a)) {
            let mut next: Vec<u32> = s.iter().copied().filter(|f| !a.del.contains(f)).collect();
            next.extend(&a.add);
            next.sort_unstable();
            next.dedup();
            if !dist.contains_key(&next) {
                dist.insert(next.clone(), d + 1);
                queue.push_back(next);
            }
        }
    }
    assert!(
        dist.len() < 200_000,
        "the test task is too large to enumerate"
    );
    dist
}

fn optimal_length(task: &GroundTask) -> Option<u32> {
    reachable(task)
        .into_iter()
        .filter(|(s, _)| task.is_goal(s))
        .map(|(_, d)| d)
        .min()
}

/// The first named group holding `fact`.
fn group_with<'a>(
    groups: &'a [(GroupKind, Vec<String>)],
    fact: &str,
) -> &'a (GroupKind, Vec<String>) {
    groups
        .iter()
        .find(|(_, v)| v.iter().any(|f| f == fact))
        .unwrap_or_else(|| panic!("no group holds {fact}"))
}

/// Checks the pruned grounding's claims against an exhaustive search of the unpruned one.
fn check_sound(domain: &str, problem: &str) -> (GroundTask, GroundTask) {
    let task = lifted(domain, problem);
    let full = ground_with(&task, &off());
    let pruned = ground(&task);
    assert!(full.unsolvable.is_none() && pruned.unsolvable.is_none());
    let states = reachable(&full);
    let index: HashMap<&str, u32> = full
        .facts
        .iter()
        .enumerate()
        .map(|(i, f)| (f.as_str(), i as u32))
        .collect();
    for g in &pruned.mutex_groups.groups {
        let facts: Vec<u32> = names(&pruned, &g.facts)
            .iter()
            .map(|n| index[n.as_str()])
            .collect();
        for s in states.keys() {
            let true_facts = facts.iter().filter(|f| s.binary_search(f).is_ok()).count();
            let bound_ok = match g.kind {
                GroupKind::ExactlyOne => true_facts == 1,
                GroupKind::AtMostOne => true_facts <= 1,
            };
            assert!(
                bound_ok,
                "{}: group {:?} ({:?}) has {true_facts} true facts in the reachable state {:?}",
                pruned.problem,
                names(&pruned, &g.facts),
                g.kind,
                names(&full, s)
            );
        }
    }
    // Pruning removes only actions that never apply and (relevance) actions and facts that
    // do not matter: the reachable states of the pruned task are exactly those of the full
    // task, restricted to the facts the pruned task keeps.
    let projected: HashSet<Vec<String>> = states
        .keys()
        .map(|s| {
            let mut v: Vec<String> = names(&full, s)
                .into_iter()
                .filter(|n| pruned.fact_by_name(n).is_some())
                .collect();
            v.sort();
            v
        })
        .collect();
    let pruned_states: HashSet<Vec<String>> = reachable(&pruned)
        .keys()
        .map(|s| {
            let mut v = names(&pruned, s);
            v.sort();
            v
        })
        .collect();
    assert_eq!(
        projected, pruned_states,
        "{}: reachable states differ",
        pruned.problem
    );
    assert_eq!(
        optimal_length(&full),
        optimal_length(&pruned),
        "{}: the optimal plan length changed",
        pruned.problem
    );
    (full, pruned)
}

#[test]
fn blocks_loses_stacking_a_block_on_itself() {
    let (full, pruned) = check_sound(BLOCKS, BLOCKS3);
    for a in ["a", "b", "c"] {
        let onto_itself = format!("(stack {a} {a})");
        let off_itself = format!("(unstack {a} {a})");
        assert!(full.action_by_name(&onto_itself).is_some());
        assert!(full.action_by_name(&off_itself).is_some());
        assert_eq!(pruned.action_by_name(&onto_itself), None);
        assert_eq!(pruned.action_by_name(&off_itself), None);
        assert_eq!(pruned.fact_by_name(&format!("(on {a} {a})")), None);
    }
    assert_eq!(pruned.actions.len(), full.actions.len() - 6);
    assert_eq!(pruned.stats.mutex_actions_removed, 6);
    assert_eq!(pruned.stats.mutex_unreachable_facts, 3);
    assert_eq!(full.stats.mutex_actions_removed, 0);
    assert!(full.mutex_groups.is_empty() && full.invariants.is_empty());
}

#[test]
fn blocks_groups_are_the_textbook_ones() {
    let task = lifted(BLOCKS, BLOCKS3);
    let g = ground(&task);
    let described: Vec<String> = g
        .invariants
        .iter()
        .map(|i| i.describe(&task.domain))
        .collect();
    assert_eq!(
        described,
        [
            "(handempty) | (holding *)",
            "(on * ?0) | (clear ?0) | (holding ?0)",
            "(on ?0 *) | (ontable ?0) | (holding ?0)"
        ]
    );
    assert!(g.invariants.iter().all(|i| i.count_preserving));
    let mut groups: Vec<(GroupKind, Vec<String>)> = g
        .mutex_groups
        .named(&g)
        .into_iter()
        .map(|(k, mut v)| {
            v.sort();
            (k, v)
        })
        .collect();
    groups.sort();
    let set = |v: &[&str]| -> (GroupKind, Vec<String>) {
        let mut v: Vec<String> = v.iter().map(|s| s.to_string()).collect();
        v.sort();
        (GroupKind::ExactlyOne, v)
    };
    let mut expected = vec![set(&[
        "(handempty)",
        "(holding a)",
        "(holding b)",
        "(holding c)",
    ])];
    for (x, others) in [("a", ["b", "c"]), ("b", ["a", "c"]), ("c", ["a", "b"])] {
        // What is on x: another block, nothing (clear), or x is in the hand.
        let mut above = vec![format!("(clear {x})"), format!("(holding {x})")];
        // Where x is: on another block, on the table, or in the hand.
        let mut below = vec![format!("(ontable {x})"), format!("(holding {x})")];
        for y in others {
            above.push(format!("(on {y} {x})"));
            below.push(format!("(on {x} {y})"));
        }
        let refs = |v: &Vec<String>| set(&v.iter().map(String::as_str).collect::<Vec<_>>());
        expected.push(refs(&above));
        expected.push(refs(&below));
    }
    expected.sort();
    assert_eq!(groups, expected);
    let f = |n: &str| g.fact_by_name(n).unwrap();
    assert!(g.mutex_groups.are_mutex(f("(holding a)"), f("(clear a)")));
    assert!(g.mutex_groups.are_mutex(f("(handempty)"), f("(holding c)")));
    assert!(!g.mutex_groups.are_mutex(f("(clear a)"), f("(clear b)")));
}

#[test]
fn an_item_in_three_kinds_of_place_is_one_invariant() {
    let (_, pruned) = check_sound(DOORWAY, DOORWAY2);
    let task = lifted(DOORWAY, DOORWAY2);
    let place = pruned
        .invariants
        .iter()
        .find(|i| i.describe(&task.domain) == "(at ?0 *) | (blocking ?0 * *) | (holding ?0)")
        .expect("the item's place");
    assert!(place.count_preserving);
    let groups = pruned.mutex_groups.named(&pruned);
    let box_place = group_with(&groups, "(blocking box d r2)");
    assert_eq!(box_place.0, GroupKind::ExactlyOne);
    assert!(box_place.1.contains(&"(holding box)".to_string()));
    assert!(box_place.1.contains(&"(at box r1)".to_string()));
}

#[test]
fn hanoi_loses_moves_of_a_disc_standing_on_itself() {
    let (full, pruned) = check_sound(HANOI, HANOI3);
    for to in ["p1", "p2", "p3", "d2", "d3"] {
        let name = format!("(move d1 d1 {to})");
        assert!(full.action_by_name(&name).is_some(), "{name}");
        assert_eq!(pruned.action_by_name(&name), None, "{name}");
    }
    // Putting d1 onto itself is legal (if silly) and stays.
    assert!(pruned.action_by_name("(move d1 d2 d1)").is_some());
    assert_eq!(pruned.stats.mutex_actions_removed, 5);
}

#[test]
fn gripper_and_logistics_keep_every_action() {
    for (d, p) in [(GRIPPER, GRIPPER2), (LOGISTICS, LOGISTICS2)] {
        let (full, pruned) = check_sound(d, p);
        assert_eq!(
            full.actions.len(),
            pruned.actions.len(),
            "{}",
            pruned.problem
        );
        assert!(!pruned.mutex_groups.is_empty());
    }
}

#[test]
fn h2_finds_what_the_invariants_miss() {
    let task = lifted(DEPOT, DEPOT1);
    let invariants_only = ground_with(
        &task,
        &GroundOptions {
            h2: H2Mode::Never,
            ..GroundOptions::default()
        },
    );
    // Lifting c at a from qb, which stands at b: the crate would be at two places.
    let impossible = "(lift ha c qb a)";
    assert!(invariants_only.action_by_name(impossible).is_some());
    assert!(!invariants_only.stats.h2);
    let (_, pruned) = check_sound(DEPOT, DEPOT1);
    assert!(pruned.stats.h2 && pruned.stats.h2_actions_removed > 0);
    assert_eq!(pruned.action_by_name(impossible), None);
    assert!(pruned.action_by_name("(lift hb c qb b)").is_some());
}

#[test]
fn a_delete_cancelled_by_an_add_does_not_balance() {
    let (_, pruned) = check_sound(CANCEL, CANCEL1);
    let task = lifted(CANCEL, CANCEL1);
    let described: Vec<String> = pruned
        .invariants
        .iter()
        .map(|i| i.describe(&task.domain))
        .collect();
    assert!(described.contains(&"(p *)".to_string()), "{described:?}");
    assert!(!described.iter().any(|d| d.contains("(q")), "{described:?}");
    assert!(pruned.action_by_name("(both o1)").is_some());
    assert!(pruned.unsolvable.is_none());
}

#[test]
fn an_action_that_destroys_makes_a_group_at_most_one() {
    let (_, pruned) = check_sound(HAND, HAND2);
    let groups = pruned.mutex_groups.named(&pruned);
    let hand = group_with(&groups, "(empty)");
    assert_eq!(hand.0, GroupKind::AtMostOne);
    assert!(!groups
        .iter()
        .any(|(_, v)| v.contains(&"(left a)".to_string()) && v.contains(&"(right a)".to_string())));
}

#[test]
fn mutex_goals_are_unsolvable() {
    let task = lifted(
        BLOCKS,
        "(define (problem two) (:domain blocks) (:objects a b - block)
          (:init (clear a) (clear b) (ontable a) (ontable b) (handempty))
          (:goal (and (holding a) (holding b))))",
    );
    let g = ground(&task);
    let why = g.unsolvable.as_deref().expect("proved unsolvable");
    assert!(
        why.contains("(holding a)") && why.contains("mutex"),
        "{why}"
    );
    assert!(ground_with(&task, &off()).unsolvable.is_none());
}

#[test]
fn an_initial_state_breaking_an_invariant_drops_that_instance_only() {
    // Two blocks in the hand at once: the hand's group does not hold, the others still do.
    let task = lifted(
        BLOCKS,
        "(define (problem odd) (:domain blocks) (:objects a b c - block)
          (:init (holding a) (holding b) (clear c) (ontable c))
          (:goal (and (on a c))))",
    );
    let g = ground(&task);
    assert!(g
        .mutex_groups
        .named(&g)
        .iter()
        .all(|(_, v)| !v.contains(&"(holding b)".to_string())
            || !v.contains(&"(holding a)".to_string())));
    assert!(g.action_by_name("(stack a c)").is_some());
    check_sound(
        BLOCKS,
        "(define (problem odd) (:domain blocks) (:objects a b c - block)
          (:init (holding a) (holding b) (clear c) (ontable c)) (:goal (and (on a c))))",
    );
}

#[test]
fn grounding_is_deterministic() {
    let task = lifted(LOGISTICS, LOGISTICS2);
    let a = serde_json::to_string(&ground(&task).mutex_groups).unwrap();
    for _ in 0..3 {
        assert_eq!(
            serde_json::to_string(&ground(&task).mutex_groups).unwrap(),
            a
        );
    }
    // Everything but the clock readings.
    let timeless = || {
        let mut t = ground(&task);
        t.stats.seconds = 0.0;
        t.stats.mutex_seconds = 0.0;
        t.stats.h2_seconds = 0.0;
        serde_json::to_string(&t).unwrap()
    };
    assert_eq!(timeless(), timeless());
}

/// Completion reads an instance with one true atom as a mutex, and one with two as nothing:
/// the invariant does not hold there.
#[test]
fn completion_ignores_an_instance_the_state_breaks() {
    let task = lifted(BLOCKS, BLOCKS3);
    let invariants =
        invariants::synthesize(&task.domain, invariants::DEFAULT_CANDIDATE_LIMIT).invariants;
    let atom = |predicate: &str, args: &[&str]| GroundAtom {
        predicate: task.domain.predicate_id(predicate).unwrap(),
        args: args.iter().map(|o| task.object_id(o).unwrap()).collect(),
    };
    let hand_settled = |state: &[GroundAtom]| {
        completion::open_instances(&task, &invariants, state)
            .iter()
            .any(|o| o.candidates == [atom("handempty", &[])])
    };
    let placed = [
        atom("on", &["a", "b"]),
        atom("ontable", &["b"]),
        atom("ontable", &["c"]),
    ];
    assert!(hand_settled(&placed));
    // a in two places: its place says nothing, so the hand may hold a.
    let mut broken = placed.to_vec();
    broken.push(atom("ontable", &["a"]));
    assert!(!hand_settled(&broken));
}
