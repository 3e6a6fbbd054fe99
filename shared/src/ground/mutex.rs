//! Mutex groups over ground facts, and the operator pruning they allow.
//!
//! [`MutexGroups`] are the instances of the lifted invariants ([`super::invariants`]) over the
//! reachable facts: each [`MutexGroup`] is a sorted list of fact indices of which at most one
//! is true in every reachable state. Instances with two true atoms in the initial state do not
//! hold and are left out. A group is [`GroupKind::ExactlyOne`] when the initial state has one
//! of its facts and no ground action deletes one without adding another.
//!
//! Pruning ([`prune_mutex_actions`]) removes every action whose precondition holds two facts of
//! one group (no reachable state satisfies it), then recomputes relaxed reachability over the
//! remaining actions, which removes the facts only those actions added (blocks: `(on a a)`
//! after `(stack a a)`) and the actions that needed them. Groups do not depend on which
//! actions remain, so one pass reaches the fixpoint.

use super::invariants::Invariant;
use super::GroundTask;
use rustc_hash::{FxHashMap, FxHashSet};
use serde::{Deserialize, Serialize};

/// Whether a group always has a true fact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GroupKind {
    /// Exactly one fact is true in every reachable state.
    ExactlyOne,
    /// At most one fact is true in every reachable state.
    AtMostOne,
}

/// Facts of which at most one (or exactly one) is true in every reachable state.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MutexGroup {
    /// Fact indices, sorted, at least two.
    pub facts: Vec<u32>,
    pub kind: GroupKind,
    /// The invariant this group instantiates (index into the grounding's invariant list).
    pub invariant: u32,
}

/// The mutex groups of a ground task, in the order of their first fact.
///
/// ```
/// use plahx_core::{pddl::{parse_task, SourceFile}, ground::{ground, GroupKind}};
/// let d = SourceFile::new("d.pddl", "(define (domain hand) (:requirements :strips)
///   (:predicates (free) (holding ?x) (on-table ?x))
///   (:action pick :parameters (?x) :precondition (and (free) (on-table ?x))
///     :effect (and (holding ?x) (not (free)) (not (on-table ?x))))
///   (:action drop :parameters (?x) :precondition (holding ?x)
///     :effect (and (free) (on-table ?x) (not (holding ?x)))))");
/// let p = SourceFile::new("p.pddl", "(define (problem p) (:domain hand) (:objects a b)
///   (:init (free) (on-table a) (on-table b)) (:goal (and (holding a))))");
/// let task = ground(&parse_task(&d, &p).unwrap().0);
/// let hand = task.mutex_groups.named(&task);
/// assert!(hand.contains(&(GroupKind::ExactlyOne,
///     vec!["(free)".to_string(), "(holding a)".into(), "(holding b)".into()])));
/// let (free, held) = (task.fact_by_name("(free)").unwrap(), task.fact_by_name("(holding a)").unwrap());
/// assert!(task.mutex_groups.are_mutex(free, held));
/// ```
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MutexGroups {
    pub groups: Vec<MutexGroup>,
}

impl MutexGroups {
    pub fn len(&self) -> usize {
        self.groups.len()
    }

    pub fn is_empty(&self) -> bool {
        self.groups.is_empty()
    }

    /// Whether two distinct facts can never be true together according to some group.
    pub fn are_mutex(&self, f: u32, g: u32) -> bool {
        f != g
            && self.groups.iter().any(|grp| {
                grp.facts.binary_search(&f).is_ok() && grp.facts.binary_search(&g).is_ok()
            })
    }

    /// Each group as its kind and fact names, for reports and tests.
    pub fn named(&self, task: &GroundTask) -> Vec<(GroupKind, Vec<String>)> {
        self.groups
            .iter()
            .map(|g| {
                let names = g
                    .facts
                    .iter()
                    .map(|&f| task.facts[f as usize].clone())
                    .collect();
                (g.kind, names)
            })
            .collect()
    }

    /// For each fact below `facts`, the groups containing it.
    fn by_fact(&self, facts: usize) -> Csr {
        Csr::build(
            facts,
            self.groups
                .iter()
                .enumerate()
                .flat_map(|(gi, g)| g.facts.iter().map(move |&f| (f, gi as u32))),
        )
    }

    /// Two facts of `facts` that share a group, if any. `scratch` is reused between calls.
    fn mutex_pair(
        facts: &[u32],
        by_fact: &Csr,
        scratch: &mut Vec<(u32, u32)>,
    ) -> Option<(u32, u32)> {
        // Preconditions are short and facts belong to few groups: a linear scan beats a map.
        scratch.clear();
        for &f in facts {
            for &g in by_fact.get(f) {
                if let Some(&(_, other)) = scratch.iter().find(|(h, _)| *h == g) {
                    if other != f {
                        return Some((other, f));
                    }
                }
                scratch.push((g, f));
            }
        }
        None
    }

    /// Keeps the facts `new_index` maps (others are `u32::MAX`), renumbered; drops groups left
    /// with fewer than two facts.
    pub(super) fn remap(&mut self, new_index: &[u32]) {
        for g in &mut self.groups {
            g.facts = g
                .facts
                .iter()
                .map(|&f| new_index[f as usize])
                .filter(|&f| f != u32::MAX)
                .collect();
        }
        self.groups.retain(|g| g.facts.len() >= 2);
    }

    /// Sets each group's kind from the task's initial state and actions, and drops groups
    /// whose fact set repeats an earlier one.
    pub(super) fn classify(&mut self, task_init: &[u32], actions: &[super::GroundAction]) {
        let mut seen: FxHashSet<Vec<u32>> = FxHashSet::default();
        self.groups.retain(|g| seen.insert(g.facts.clone()));
        let n_facts = self
            .groups
            .iter()
            .flat_map(|g| g.facts.last())
            .max()
            .map_or(0, |&f| f as usize + 1);
        let by_fact = self.by_fact(n_facts);
        let groups_of = |f: u32| by_fact.get(f);
        let mut init_count = vec![0u32; self.groups.len()];
        for &f in task_init {
            for &g in groups_of(f) {
                init_count[g as usize] += 1;
            }
        }
        let mut may_empty: Vec<bool> = init_count.iter().map(|&c| c != 1).collect();
        let mut added: Vec<u32> = Vec::new();
        for a in actions {
            added.clear();
            for &f in &a.add {
                added.extend_from_slice(groups_of(f));
            }
            for &f in &a.del {
                for &g in groups_of(f) {
                    if !added.contains(&g) {
                        may_empty[g as usize] = true;
                    }
                }
            }
        }
        for (g, empty) in self.groups.iter_mut().zip(may_empty) {
            g.kind = if empty {
                GroupKind::AtMostOne
            } else {
                GroupKind::ExactlyOne
            };
        }
    }
}

/// Instantiates invariants over the fluent facts (`fact_atoms[f]` = `[predicate, args…]`).
/// Instances with two true facts in `init` are dropped; kinds are set later by `classify`.
pub(super) fn instantiate(
    invariants: &[Invariant],
    fact_atoms: &[&[u32]],
    init: &[u32],
) -> MutexGroups {
    let mut by_predicate: FxHashMap<u32, Vec<u32>> = FxHashMap::default();
    for (i, inv) in invariants.iter().enumerate() {
        for p in &inv.parts {
            by_predicate.entry(p.predicate).or_default().push(i as u32);
        }
    }
    let mut index: FxHashMap<(u32, Vec<u32>), usize> = FxHashMap::default();
    let mut groups: Vec<MutexGroup> = Vec::new();
    for (f, atom) in fact_atoms.iter().enumerate() {
        let Some(invs) = by_predicate.get(&atom[0]) else {
            continue;
        };
        for &i in invs {
            let inv = &invariants[i as usize];
            let part = inv.part(atom[0]).expect("indexed by its predicates");
            let key = (i, part.instance(&atom[1..], inv.params));
            let gi = *index.entry(key).or_insert_with(|| {
                groups.push(MutexGroup {
                    facts: Vec::new(),
                    kind: GroupKind::AtMostOne,
                    invariant: i,
                });
                groups.len() - 1
            });
            groups[gi].facts.push(f as u32);
        }
    }
    let mut init_count = vec![0u32; groups.len()];
    let mut groups_of_init = Vec::new();
    for &f in init {
        groups_of_init.clear();
        let atom = fact_atoms[f as usize];
        for &i in by_predicate.get(&atom[0]).into_iter().flatten() {
            let inv = &invariants[i as usize];
            let part = inv.part(atom[0]).expect("indexed by its predicates");
            groups_of_init.push(index[&(i, part.instance(&atom[1..], inv.params))]);
        }
        for &g in &groups_of_init {
            init_count[g] += 1;
        }
    }
    let groups = groups
        .into_iter()
        .zip(init_count)
        .filter(|(g, c)| *c <= 1 && g.facts.len() >= 2)
        .map(|(g, _)| g)
        .collect();
    MutexGroups { groups }
}

/// What [`prune_mutex_actions`] removed.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Pruned {
    pub mutex_actions: usize,
    pub unreachable_actions: usize,
    pub unreachable_facts: usize,
}

/// Removes actions with mutex preconditions, then facts and actions no longer relaxed-reachable
/// (see the module header). Sets `task.unsolvable` when two goal facts are mutex.
pub(super) fn prune_mutex_actions(task: &mut GroundTask) -> Pruned {
    let by_fact = task.mutex_groups.by_fact(task.facts.len());
    let mut scratch = Vec::new();
    if let Some((f, g)) = MutexGroups::mutex_pair(&task.goal, &by_fact, &mut scratch) {
        task.unsolvable.get_or_insert(format!(
            "the goal facts {} and {} are mutex: no reachable state has both",
            task.facts[f as usize], task.facts[g as usize]
        ));
        return Pruned::default();
    }
    let before = task.actions.len();
    task.actions
        .retain(|a| MutexGroups::mutex_pair(&a.pre, &by_fact, &mut scratch).is_none());
    let mutex_actions = before - task.actions.len();
    if mutex_actions == 0 {
        return Pruned::default(); // every fact stays reachable
    }
    let (reached, fired) = relaxed_reachability(task);
    let before = task.actions.len();
    let mut fired = fired.into_iter();
    task.actions
        .retain(|_| fired.next().expect("one flag per action"));
    let unreachable_actions = before - task.actions.len();
    let unreachable_facts = reached.iter().filter(|r| !**r).count();
    if let Some(&g) = task.goal.iter().find(|&&g| !reached[g as usize]) {
        task.unsolvable.get_or_insert(format!(
            "goal {} is unreachable once actions with mutex preconditions are removed",
            task.facts[g as usize]
        ));
    }
    super::retain_facts(task, &reached);
    Pruned {
        mutex_actions,
        unreachable_actions,
        unreachable_facts,
    }
}

/// Relaxed reachability from the initial state over the task's actions: which facts are
/// reached, and which actions fire (when their last precondition is reached).
fn relaxed_reachability(task: &GroundTask) -> (Vec<bool>, Vec<bool>) {
    let n = task.facts.len();
    let readers = Csr::build(
        n,
        task.actions
            .iter()
            .enumerate()
            .flat_map(|(i, a)| a.pre.iter().map(move |&f| (f, i as u32))),
    );
    let mut missing: Vec<usize> = task.actions.iter().map(|a| a.pre.len()).collect();
    let mut reached = vec![false; n];
    let mut queue: Vec<u32> = Vec::new();
    let reach = |f: u32, reached: &mut Vec<bool>, queue: &mut Vec<u32>| {
        if !reached[f as usize] {
            reached[f as usize] = true;
            queue.push(f);
        }
    };
    for &f in &task.init {
        reach(f, &mut reached, &mut queue);
    }
    for (a, _) in task.actions.iter().zip(&missing).filter(|(_, &m)| m == 0) {
        for &f in &a.add {
            reach(f, &mut reached, &mut queue);
        }
    }
    while let Some(f) = queue.pop() {
        for &i in readers.get(f) {
            missing[i as usize] -= 1;
            if missing[i as usize] == 0 {
                for &g in &task.actions[i as usize].add {
                    reach(g, &mut reached, &mut queue);
                }
            }
        }
    }
    (reached, missing.iter().map(|&m| m == 0).collect())
}

/// A list of values per key (`0..keys`), stored flat: one allocation instead of one per key.
struct Csr {
    start: Vec<u32>,
    values: Vec<u32>,
}

impl Csr {
    /// From `(key, value)` pairs; each key's values keep their order.
    fn build(keys: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Csr {
        let mut start = vec![0u32; keys + 1];
        for (k, _) in pairs.clone() {
            start[k as usize + 1] += 1;
        }
        for k in 0..keys {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut values = vec![0u32; start[keys] as usize];
        for (k, v) in pairs {
            values[fill[k as usize] as usize] = v;
            fill[k as usize] += 1;
        }
        Csr { start, values }
    }

    /// The values of `key`; none for a key out of range.
    fn get(&self, key: u32) -> &[u32] {
        let k = key as usize;
        if k + 1 >= self.start.len() {
            return &[];
        }
        &self.values[self.start[k] as usize..self.start[k + 1] as usize]
    }
}
