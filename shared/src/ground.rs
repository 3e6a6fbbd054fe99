//! Grounding: from the lifted model to a task over numbered facts and actions.
//!
//! The grounder explores the delete relaxation from the initial state, the way Fast Downward's
//! translator does with its Datalog program, but directly: a queue of newly reached atoms
//! drives instantiation. When an atom `f` is taken from the queue, every schema precondition
//! that unifies with `f` seeds a partial binding, which is completed by joining the schema's
//! other positive preconditions against all atoms reached so far. An action is therefore found
//! when its *last* precondition atom is dequeued, and every action found is relaxed-reachable.
//!
//! Predicates that no schema adds or deletes are *static*: their atoms are read from `:init`,
//! evaluated during grounding (negative static preconditions exactly), and removed from the
//! result. The output keeps only fluent facts; |F| and |A| below are the paper's Table 3 sizes.
//!
//! Further reductions, each counted in [`GroundStats`]: a delete of an atom that is also added
//! is dropped (PDDL applies deletes first); negative preconditions and deletes of atoms that are
//! never reachable are dropped (always true / no-ops); actions that change nothing are dropped;
//! actions whose preconditions are mutex are dropped, with the facts and actions that only they
//! made reachable (mutex groups from lifted invariant synthesis, see [`invariants`] and
//! [`mutex`]; [`GroundOptions::mutex_pruning`] switches this off); facts and actions irrelevant
//! to the goal are dropped (backward relevance, see [`prune_irrelevant`]); and of actions with
//! identical preconditions and effects only the first is kept.
//!
//! Nothing here depends on hash iteration order or on the clock (only `stats.seconds` does):
//! hash maps are used for lookups only, and every output list follows the order in which atoms
//! and actions were reached.

pub mod completion;
mod h2;
pub mod invariants;
pub mod mutex;
#[cfg(test)]
mod tests;

pub use invariants::Invariant;
pub use mutex::{GroupKind, MutexGroup, MutexGroups};

use crate::pddl::{Arg, LiftedAtom, LiftedTask, ObjectId, Schema};
use rustc_hash::{FxHashMap, FxHashSet};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::time::Instant;

/// A ground action over fact indices. All lists are sorted and free of duplicates.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct GroundAction {
    /// `(schema arg …)`, as written in plans.
    pub name: String,
    pub schema: u32,
    pub args: Vec<ObjectId>,
    pub pre: Vec<u32>,
    pub pre_neg: Vec<u32>,
    pub add: Vec<u32>,
    pub del: Vec<u32>,
    pub cost: u32,
}

/// Sizes and reductions of one grounding.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GroundStats {
    pub schemas: usize,
    pub objects: usize,
    /// Atoms of static predicates in `:init`.
    pub static_atoms: usize,
    /// |F|: fluent facts that are relaxed-reachable and relevant to the goal.
    pub facts: usize,
    /// |A|: ground actions after every reduction.
    pub actions: usize,
    /// Fluent facts and actions reachable in the delete relaxation, before relevance pruning.
    pub reachable_facts: usize,
    pub reachable_actions: usize,
    pub irrelevant_facts_removed: usize,
    pub irrelevant_actions_removed: usize,
    pub duplicate_actions_removed: usize,
    pub noop_actions_removed: usize,
    /// Lifted invariants found (see [`invariants`]); 0 with mutex pruning off.
    #[serde(default)]
    pub invariants: usize,
    /// Mutex groups of the final task.
    #[serde(default)]
    pub mutex_groups: usize,
    /// Actions removed because two of their preconditions are mutex.
    #[serde(default)]
    pub mutex_actions_removed: usize,
    /// Facts and actions no longer relaxed-reachable once those actions are gone.
    #[serde(default)]
    pub mutex_unreachable_facts: usize,
    #[serde(default)]
    pub mutex_unreachable_actions: usize,
    /// Actions whose preconditions h² proves mutex, and facts it proves unreachable (see
    /// [`GroundOptions::h2`]).
    #[serde(default)]
    pub h2_actions_removed: usize,
    #[serde(default)]
    pub h2_unreachable_facts: usize,
    /// Whether the h² pass ran.
    #[serde(default)]
    pub h2: bool,
    /// Of `seconds`: invariant synthesis and mutex pruning, and the h² pass.
    #[serde(default)]
    pub mutex_seconds: f64,
    #[serde(default)]
    pub h2_seconds: f64,
    pub seconds: f64,
}

/// When the h² pass runs (see [`h2`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum H2Mode {
    /// On tasks of at most [`H2_MAX_FACTS`] facts and [`H2_MAX_WORK`] actions × facts after the
    /// invariants: its memory is quadratic in the facts and a sweep costs about |A|·|F|, so
    /// the task's size, never the clock, decides.
    #[default]
    Auto,
    Always,
    Never,
}

/// [`H2Mode::Auto`]'s limit on facts (a 3 MiB pair matrix).
pub const H2_MAX_FACTS: usize = 5_000;
/// [`H2Mode::Auto`]'s limit on actions × facts. On the IPC sets the largest task under it
/// (depot p22, 22852 × 1602) spends 0.14 s in h², which removes 25 % of its actions; above it,
/// logistics98 tasks spend up to 0.34 s and h² removes nothing there.
pub const H2_MAX_WORK: u64 = 40_000_000;

/// How to ground.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct GroundOptions {
    /// Synthesise invariants and remove actions with mutex preconditions (default on). Off,
    /// grounding is as before this reduction existed and `mutex_groups` stays empty: for
    /// measuring what the pruning buys.
    pub mutex_pruning: bool,
    /// Candidates the invariant synthesis checks at most (a count, not a time limit, so the
    /// result never depends on machine load).
    pub invariant_candidates: usize,
    /// After the invariants, run h² (pairwise reachability) and remove the actions and facts
    /// it rules out; only with `mutex_pruning`.
    pub h2: H2Mode,
}

impl Default for GroundOptions {
    fn default() -> Self {
        GroundOptions {
            mutex_pruning: true,
            invariant_candidates: invariants::DEFAULT_CANDIDATE_LIMIT,
            h2: H2Mode::Auto,
        }
    }
}

/// A grounded task: plain data that owns everything, so it can be sent to other processes.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GroundTask {
    pub domain: String,
    pub problem: String,
    /// Fact names such as `(on a b)`, by index.
    pub facts: Vec<String>,
    pub actions: Vec<GroundAction>,
    /// True facts of the initial state, sorted.
    pub init: Vec<u32>,
    /// Facts that must hold at the end, sorted.
    pub goal: Vec<u32>,
    /// Facts that must not hold at the end, sorted.
    pub goal_neg: Vec<u32>,
    /// Why no plan can exist, when grounding already proves it.
    pub unsolvable: Option<String>,
    pub stats: GroundStats,
    /// The lifted invariants the mutex groups instantiate.
    #[serde(default)]
    pub invariants: Vec<Invariant>,
    /// Sets of facts of which at most (or exactly) one holds in every reachable state.
    #[serde(default)]
    pub mutex_groups: MutexGroups,
}

impl GroundTask {
    /// Index of the action with this name (`(stack a b)`), if grounded.
    pub fn action_by_name(&self, name: &str) -> Option<u32> {
        self.actions
            .iter()
            .position(|a| a.name == name)
            .map(|i| i as u32)
    }

    /// Index of the fact with this name (`(on a b)`), if reachable.
    pub fn fact_by_name(&self, name: &str) -> Option<u32> {
        self.facts.iter().position(|f| f == name).map(|i| i as u32)
    }

    /// Simulates a sequence of action indices from the initial state; returns the index of the
    /// first inapplicable step, or `Ok(final state)` as a sorted fact list.
    ///
    /// ```
    /// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
    /// # let d = SourceFile::new("d", "(define (domain d) (:predicates (p) (q)) (:action a :parameters () :precondition (p) :effect (and (q) (not (p)))))");
    /// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:init (p)) (:goal (q)))");
    /// let task = ground(&parse_task(&d, &p).unwrap().0);
    /// let end = task.simulate(&[0]).unwrap();
    /// assert!(task.is_goal(&end));
    /// assert_eq!(task.simulate(&[0, 0]), Err(1));
    /// ```
    pub fn simulate(&self, plan: &[u32]) -> Result<Vec<u32>, usize> {
        let mut state: FxHashSet<u32> = self.init.iter().copied().collect();
        for (i, &a) in plan.iter().enumerate() {
            let a = &self.actions[a as usize];
            if !a.pre.iter().all(|f| state.contains(f))
                || a.pre_neg.iter().any(|f| state.contains(f))
            {
                return Err(i);
            }
            for f in &a.del {
                state.remove(f);
            }
            state.extend(a.add.iter().copied());
        }
        let mut v: Vec<u32> = state.into_iter().collect();
        v.sort_unstable();
        Ok(v)
    }

    /// Whether a sorted fact list satisfies the goal.
    pub fn is_goal(&self, state: &[u32]) -> bool {
        self.unsolvable.is_none()
            && self.goal.iter().all(|f| state.binary_search(f).is_ok())
            && self
                .goal_neg
                .iter()
                .all(|f| state.binary_search(f).is_err())
    }
}

/// Key of an atom in the grounder's tables: `[predicate, args…]`.
type AtomKey = Box<[u32]>;

struct Grounder<'t> {
    task: &'t LiftedTask,
    is_static: Vec<bool>,
    atom_ids: FxHashMap<AtomKey, u32>,
    atoms: Vec<AtomKey>,
    by_predicate: Vec<Vec<u32>>,
    /// (predicate, argument position, object) → atoms with that object at that position: the
    /// join reads the shortest such list instead of every atom of the predicate.
    by_argument: FxHashMap<(u32, u32, u32), Vec<u32>>,
    queue: VecDeque<u32>,
    /// For each predicate, the (schema, precondition index) pairs it can trigger.
    triggers: Vec<Vec<(usize, usize)>>,
    /// Per schema and parameter: the objects it may take, as a list and as a membership test.
    candidates: Vec<Vec<Vec<ObjectId>>>,
    allowed: Vec<Vec<Vec<bool>>>,
    seen_actions: FxHashSet<Box<[u32]>>,
    /// Instantiated actions: schema and arguments.
    found: Vec<(usize, Vec<ObjectId>)>,
}

const UNBOUND: u32 = u32::MAX;

/// Grounds a lifted task with the default [`GroundOptions`].
///
/// ```
/// use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground};
/// let d = SourceFile::new("d.pddl", "(define (domain d) (:requirements :strips :typing) \
///     (:types block) (:predicates (clear ?x - block) (held ?x - block)) \
///     (:action grab :parameters (?x - block) :precondition (clear ?x) \
///        :effect (and (held ?x) (not (clear ?x)))))");
/// let p = SourceFile::new("p.pddl", "(define (problem p) (:domain d) (:objects a b - block) \
///     (:init (clear a)) (:goal (held a)))");
/// let task = ground(&parse_task(&d, &p).unwrap().0);
/// assert_eq!(task.actions.len(), 1); // grab b is unreachable
/// assert_eq!(task.actions[0].name, "(grab a)");
/// assert_eq!(task.stats.facts, 2);   // (clear a), (held a)
/// ```
pub fn ground(task: &LiftedTask) -> GroundTask {
    ground_with(task, &GroundOptions::default())
}

/// Grounds a lifted task.
///
/// ```
/// use plahx_core::{pddl::{parse_task, SourceFile}, ground::{ground_with, GroundOptions}};
/// let d = SourceFile::new("d.pddl", "(define (domain walk) (:predicates (at ?x) (seen ?x)) \
///     (:action go :parameters (?x ?y) :precondition (at ?x) :effect (and (at ?y) (not (at ?x)))) \
///     (:action look :parameters (?x ?y) :precondition (and (at ?x) (at ?y)) :effect (seen ?x)))");
/// let p = SourceFile::new("p.pddl", "(define (problem p) (:domain walk) (:objects a b) \
///     (:init (at a)) (:goal (seen a)))");
/// let task = parse_task(&d, &p).unwrap().0;
/// // The walker is at one place at a time (invariant `(at *)`): `(look a b)` never applies.
/// let pruned = ground_with(&task, &GroundOptions::default());
/// assert_eq!(pruned.action_by_name("(look a b)"), None);
/// assert_eq!(pruned.stats.mutex_actions_removed, 2); // (look a b), (look b a)
/// let off = GroundOptions { mutex_pruning: false, ..GroundOptions::default() };
/// assert!(ground_with(&task, &off).action_by_name("(look a b)").is_some());
/// ```
pub fn ground_with(task: &LiftedTask, options: &GroundOptions) -> GroundTask {
    let start = Instant::now();
    let dom = &task.domain;
    let n_preds = dom.predicates.len();
    let mut is_static = vec![true; n_preds];
    for s in &dom.schemas {
        for a in s.add.iter().chain(&s.del) {
            is_static[a.predicate as usize] = false;
        }
    }
    let mut triggers = vec![Vec::new(); n_preds];
    for (si, s) in dom.schemas.iter().enumerate() {
        for (k, a) in s.pre.iter().enumerate() {
            triggers[a.predicate as usize].push((si, k));
        }
    }
    let candidates: Vec<Vec<Vec<ObjectId>>> = dom
        .schemas
        .iter()
        .map(|s| s.params.iter().map(|p| task.candidates(&p.types)).collect())
        .collect();
    let allowed = candidates
        .iter()
        .map(|params| {
            params
                .iter()
                .map(|objs| {
                    let mut v = vec![false; task.objects.len()];
                    for &o in objs {
                        v[o as usize] = true;
                    }
                    v
                })
                .collect()
        })
        .collect();
    let mut g = Grounder {
        task,
        is_static,
        atom_ids: FxHashMap::default(),
        atoms: Vec::new(),
        by_predicate: vec![Vec::new(); n_preds],
        by_argument: FxHashMap::default(),
        queue: VecDeque::new(),
        triggers,
        candidates,
        allowed,
        seen_actions: FxHashSet::default(),
        found: Vec::new(),
    };
    for a in &task.init {
        let mut key = Vec::with_capacity(1 + a.args.len());
        key.push(a.predicate);
        key.extend_from_slice(&a.args);
        g.intern(key.into_boxed_slice());
    }
    let mut complete: Vec<Box<[u32]>> = Vec::new();
    let mut bound = Vec::new();
    // Schemas without positive preconditions are instantiated once, up front.
    for (si, s) in dom.schemas.iter().enumerate() {
        if s.pre.is_empty() {
            let mut binding = vec![UNBOUND; s.params.len()];
            g.enumerate_free(si, &mut binding, &mut complete);
            g.record(si, &mut complete);
        }
    }
    let mut binding = Vec::new();
    let mut remaining = Vec::new();
    while let Some(f) = g.queue.pop_front() {
        let pred = g.atoms[f as usize][0] as usize;
        for t in 0..g.triggers[pred].len() {
            let (si, k) = g.triggers[pred][t];
            let s = &dom.schemas[si];
            binding.clear();
            binding.resize(s.params.len(), UNBOUND);
            bound.clear();
            if !g.unify(
                si,
                &s.pre[k],
                &g.atoms[f as usize][1..],
                &mut binding,
                &mut bound,
            ) {
                continue;
            }
            remaining.clear();
            remaining.extend((0..s.pre.len()).filter(|&i| i != k));
            g.join(si, &mut binding, &mut remaining, &mut complete);
            g.record(si, &mut complete);
        }
    }
    g.finish(options, start)
}

impl<'t> Grounder<'t> {
    fn intern(&mut self, key: AtomKey) -> u32 {
        if let Some(&id) = self.atom_ids.get(&key) {
            return id;
        }
        let id = self.atoms.len() as u32;
        self.by_predicate[key[0] as usize].push(id);
        for (pos, &o) in key[1..].iter().enumerate() {
            self.by_argument
                .entry((key[0], pos as u32, o))
                .or_default()
                .push(id);
        }
        self.atom_ids.insert(key.clone(), id);
        self.atoms.push(key);
        self.queue.push_back(id);
        id
    }

    /// Extends `binding` so that `atom` matches the ground `args`; records newly bound
    /// parameters in `bound` so the caller can undo them.
    fn unify(
        &self,
        si: usize,
        atom: &LiftedAtom,
        args: &[u32],
        binding: &mut [u32],
        bound: &mut Vec<usize>,
    ) -> bool {
        let mark = bound.len();
        for (a, &o) in atom.args.iter().zip(args) {
            let ok = match *a {
                Arg::Object(c) => c == o,
                Arg::Param(p) => {
                    let p = p as usize;
                    if binding[p] == UNBOUND {
                        if self.allowed[si][p][o as usize] {
                            binding[p] = o;
                            bound.push(p);
                            true
                        } else {
                            false
                        }
                    } else {
                        binding[p] == o
                    }
                }
            };
            if !ok {
                for &p in &bound[mark..] {
                    binding[p] = UNBOUND;
                }
                bound.truncate(mark);
                return false;
            }
        }
        true
    }

    /// Completes `binding` by joining the `remaining` positive preconditions against the atoms
    /// reached so far; every complete binding that passes the rest of the precondition is
    /// appended to `out`. Reads only: the caller records the results.
    fn join(
        &self,
        si: usize,
        binding: &mut Vec<u32>,
        remaining: &mut Vec<usize>,
        out: &mut Vec<Box<[u32]>>,
    ) {
        let schema: &Schema = &self.task.domain.schemas[si];
        if remaining.is_empty() {
            self.enumerate_free(si, binding, out);
            return;
        }
        let value = |x: &Arg, binding: &[u32]| match *x {
            Arg::Object(o) => Some(o),
            Arg::Param(p) => Some(binding[p as usize]).filter(|&b| b != UNBOUND),
        };
        // The atom with the shortest candidate list goes next.
        let candidates = |k: usize, binding: &[u32]| -> &[u32] {
            let a = &schema.pre[k];
            let mut best: &[u32] = &self.by_predicate[a.predicate as usize];
            for (pos, x) in a.args.iter().enumerate() {
                if let Some(o) = value(x, binding) {
                    let list = self
                        .by_argument
                        .get(&(a.predicate, pos as u32, o))
                        .map_or(&[][..], |v| v.as_slice());
                    if list.len() < best.len() {
                        best = list;
                    }
                }
            }
            best
        };
        let (pos, &k) = remaining
            .iter()
            .enumerate()
            .min_by_key(|(_, &k)| candidates(k, binding).len())
            .unwrap();
        remaining.swap_remove(pos);
        let atom = &schema.pre[k];
        let mut bound = Vec::new();
        for &id in candidates(k, binding) {
            if self.unify(si, atom, &self.atoms[id as usize][1..], binding, &mut bound) {
                self.join(si, binding, remaining, out);
                for &p in &bound {
                    binding[p] = UNBOUND;
                }
                bound.clear();
            }
        }
        remaining.push(k);
        let last = remaining.len() - 1;
        remaining.swap(pos, last);
    }

    /// Enumerates parameters that no positive precondition binds, then checks (in)equalities
    /// and static negative preconditions; appends each surviving binding to `out`.
    fn enumerate_free(&self, si: usize, binding: &mut Vec<u32>, out: &mut Vec<Box<[u32]>>) {
        if let Some(p) = binding.iter().position(|&b| b == UNBOUND) {
            for &o in &self.candidates[si][p] {
                binding[p] = o;
                self.enumerate_free(si, binding, out);
            }
            binding[p] = UNBOUND;
            return;
        }
        let schema = &self.task.domain.schemas[si];
        let value = |a: &Arg| match *a {
            Arg::Object(o) => o,
            Arg::Param(p) => binding[p as usize],
        };
        if schema.equal.iter().any(|(x, y)| value(x) != value(y))
            || schema.not_equal.iter().any(|(x, y)| value(x) == value(y))
        {
            return;
        }
        for a in &schema.pre_neg {
            if self.is_static[a.predicate as usize]
                && self.atom_ids.contains_key(&self.key(a, binding))
            {
                return;
            }
        }
        out.push(binding.clone().into_boxed_slice());
    }

    /// Records the complete bindings of schema `si` found by a join: new actions, and their
    /// add effects as reached atoms.
    fn record(&mut self, si: usize, complete: &mut Vec<Box<[u32]>>) {
        let task = self.task;
        for binding in complete.drain(..) {
            let mut akey = Vec::with_capacity(1 + binding.len());
            akey.push(si as u32);
            akey.extend_from_slice(&binding);
            if !self.seen_actions.insert(akey.into_boxed_slice()) {
                continue;
            }
            for a in &task.domain.schemas[si].add {
                let k = self.key(a, &binding);
                self.intern(k);
            }
            self.found.push((si, binding.into_vec()));
        }
    }

    fn key(&self, a: &LiftedAtom, binding: &[u32]) -> AtomKey {
        let mut k = Vec::with_capacity(1 + a.args.len());
        k.push(a.predicate);
        k.extend(a.args.iter().map(|x| match *x {
            Arg::Object(o) => o,
            Arg::Param(p) => binding[p as usize],
        }));
        k.into_boxed_slice()
    }

    fn finish(self, options: &GroundOptions, start: Instant) -> GroundTask {
        let task = self.task;
        let dom = &task.domain;
        // Fluent facts, numbered in the order they were reached.
        let mut fact_of_atom = vec![u32::MAX; self.atoms.len()];
        let mut facts = Vec::new();
        let mut static_atoms = 0;
        for (i, k) in self.atoms.iter().enumerate() {
            if self.is_static[k[0] as usize] {
                static_atoms += 1;
            } else {
                fact_of_atom[i] = facts.len() as u32;
                facts.push(name_of(task, k));
            }
        }
        let fact = |k: &AtomKey| -> Option<u32> {
            self.atom_ids
                .get(k)
                .map(|&i| fact_of_atom[i as usize])
                .filter(|&f| f != u32::MAX)
        };
        let mut actions = Vec::with_capacity(self.found.len());
        let mut noops = 0;
        for (si, binding) in &self.found {
            let s = &dom.schemas[*si];
            let mut pre: Vec<u32> = s
                .pre
                .iter()
                .filter(|a| !self.is_static[a.predicate as usize])
                .map(|a| {
                    fact(&self.key(a, binding)).expect("preconditions of found actions are reached")
                })
                .collect();
            let mut add: Vec<u32> = s
                .add
                .iter()
                .map(|a| fact(&self.key(a, binding)).unwrap())
                .collect();
            let mut pre_neg: Vec<u32> = s
                .pre_neg
                .iter()
                .filter(|a| !self.is_static[a.predicate as usize])
                .filter_map(|a| fact(&self.key(a, binding)))
                .collect();
            let mut del: Vec<u32> = s
                .del
                .iter()
                .filter_map(|a| fact(&self.key(a, binding)))
                .collect();
            for v in [&mut pre, &mut add, &mut pre_neg, &mut del] {
                v.sort_unstable();
                v.dedup();
            }
            del.retain(|f| add.binary_search(f).is_err());
            // A negative precondition on one of its own positive preconditions: never applicable.
            if pre_neg.iter().any(|f| pre.binary_search(f).is_ok()) {
                continue;
            }
            if del.is_empty() && add.iter().all(|f| pre.binary_search(f).is_ok()) {
                noops += 1;
                continue;
            }
            actions.push(GroundAction {
                name: task.action_name(*si, binding),
                schema: *si as u32,
                args: binding.clone(),
                pre,
                pre_neg,
                add,
                del,
                cost: 1,
            });
        }
        let init_key = |a: &crate::pddl::GroundAtom| -> AtomKey {
            let mut k = vec![a.predicate];
            k.extend_from_slice(&a.args);
            k.into_boxed_slice()
        };
        let mut init: Vec<u32> = task
            .init
            .iter()
            .filter_map(|a| fact(&init_key(a)))
            .collect();
        init.sort_unstable();
        let mut unsolvable = task.goal_contradiction.clone();
        let mut goal = Vec::new();
        for a in &task.goal_pos {
            let k = init_key(a);
            if self.is_static[a.predicate as usize] {
                if !self.atom_ids.contains_key(&k) {
                    unsolvable.get_or_insert(format!("static goal {} is false", task.atom_name(a)));
                }
            } else {
                match fact(&k) {
                    Some(f) => goal.push(f),
                    None => {
                        unsolvable.get_or_insert(format!(
                            "goal {} is unreachable even ignoring deletes",
                            task.atom_name(a)
                        ));
                    }
                }
            }
        }
        let mut goal_neg = Vec::new();
        for a in &task.goal_neg {
            let k = init_key(a);
            if self.is_static[a.predicate as usize] {
                if self.atom_ids.contains_key(&k) {
                    unsolvable.get_or_insert(format!(
                        "negative goal on static {} is false",
                        task.atom_name(a)
                    ));
                }
            } else if let Some(f) = fact(&k) {
                goal_neg.push(f);
            }
        }
        goal.sort_unstable();
        goal.dedup();
        goal_neg.sort_unstable();
        goal_neg.dedup();
        if unsolvable.is_none() {
            if let Some(f) = goal.iter().find(|f| goal_neg.binary_search(f).is_ok()) {
                unsolvable = Some(format!(
                    "the goal requires {} both true and false",
                    facts[*f as usize]
                ));
            }
        }
        let stats = GroundStats {
            schemas: dom.schemas.len(),
            objects: task.objects.len(),
            static_atoms,
            reachable_facts: facts.len(),
            reachable_actions: actions.len(),
            noop_actions_removed: noops,
            ..GroundStats::default()
        };
        let mut ground = GroundTask {
            domain: dom.name.clone(),
            problem: task.problem_name.clone(),
            facts,
            actions,
            init,
            goal,
            goal_neg,
            unsolvable,
            stats,
            invariants: Vec::new(),
            mutex_groups: MutexGroups::default(),
        };
        if options.mutex_pruning && ground.unsolvable.is_none() {
            let mutex_start = Instant::now();
            let found = invariants::synthesize(dom, options.invariant_candidates);
            if found.limit_reached {
                tracing::debug!(
                    candidates = found.candidates,
                    "invariant synthesis stopped at its candidate limit"
                );
            }
            let fact_atoms: Vec<&[u32]> = self
                .atoms
                .iter()
                .filter(|k| !self.is_static[k[0] as usize])
                .map(|k| &k[..])
                .collect();
            ground.mutex_groups = mutex::instantiate(&found.invariants, &fact_atoms, &ground.init);
            ground.invariants = found.invariants;
            let pruned = mutex::prune_mutex_actions(&mut ground);
            ground.stats.invariants = ground.invariants.len();
            ground.stats.mutex_actions_removed = pruned.mutex_actions;
            ground.stats.mutex_unreachable_actions = pruned.unreachable_actions;
            ground.stats.mutex_unreachable_facts = pruned.unreachable_facts;
            ground.stats.mutex_seconds = mutex_start.elapsed().as_secs_f64();
            let (facts, actions) = (ground.facts.len(), ground.actions.len());
            let run_h2 = match options.h2 {
                H2Mode::Always => true,
                H2Mode::Never => false,
                H2Mode::Auto => {
                    facts <= H2_MAX_FACTS && (facts as u64) * (actions as u64) <= H2_MAX_WORK
                }
            };
            if ground.unsolvable.is_none() && run_h2 {
                let h2_start = Instant::now();
                let pruned = h2::prune_h2(&mut ground);
                ground.stats.h2_seconds = h2_start.elapsed().as_secs_f64();
                ground.stats.h2 = true;
                ground.stats.h2_actions_removed = pruned.actions;
                ground.stats.h2_unreachable_facts = pruned.facts;
            }
        }
        if ground.unsolvable.is_none() {
            prune_irrelevant(&mut ground);
        }
        remove_duplicates(&mut ground);
        let GroundTask {
            init,
            actions,
            mutex_groups,
            ..
        } = &mut ground;
        mutex_groups.classify(init, actions);
        ground.stats.mutex_groups = ground.mutex_groups.len();
        ground.stats.facts = ground.facts.len();
        ground.stats.actions = ground.actions.len();
        ground.stats.seconds = start.elapsed().as_secs_f64();
        tracing::debug!(stats = ?ground.stats, "grounded");
        ground
    }
}

/// Backward relevance analysis (as Fast Downward's translator does for variables).
///
/// A fact is relevant if it is a goal literal or a (positive or negative) precondition of a
/// relevant action; an action is relevant if it adds or deletes a relevant fact. Irrelevant
/// actions cannot change anything a goal depends on, and irrelevant facts are read by no
/// relevant action, so dropping both keeps every plan of the reduced task valid in the full
/// one, and projects every plan of the full task onto a plan of the reduced one. States that
/// differ only in irrelevant facts merge, which shrinks the search space.
fn prune_irrelevant(task: &mut GroundTask) {
    let n = task.facts.len();
    let mut relevant = vec![false; n];
    for &g in task.goal.iter().chain(&task.goal_neg) {
        relevant[g as usize] = true;
    }
    let mut kept = vec![false; task.actions.len()];
    loop {
        let mut changed = false;
        for (i, a) in task.actions.iter().enumerate() {
            if kept[i] || !a.add.iter().chain(&a.del).any(|&f| relevant[f as usize]) {
                continue;
            }
            kept[i] = true;
            changed = true;
            for &f in a.pre.iter().chain(&a.pre_neg) {
                relevant[f as usize] = true;
            }
        }
        if !changed {
            break;
        }
    }
    task.stats.irrelevant_actions_removed = kept.iter().filter(|k| !**k).count();
    task.stats.irrelevant_facts_removed = relevant.iter().filter(|r| !**r).count();
    let mut keep = kept.iter();
    task.actions
        .retain(|_| *keep.next().expect("one flag per action"));
    retain_facts(task, &relevant);
}

/// Keeps the facts marked in `keep`, renumbered in their order, and drops the others from
/// every list: the initial state, the goals, the mutex groups and the actions' lists. The
/// caller has already removed the actions that need a dropped fact as a precondition.
fn retain_facts(task: &mut GroundTask, keep: &[bool]) {
    let mut new_index = vec![u32::MAX; keep.len()];
    let mut facts = Vec::new();
    for (f, _) in keep.iter().enumerate().filter(|(_, k)| **k) {
        new_index[f] = facts.len() as u32;
        facts.push(std::mem::take(&mut task.facts[f]));
    }
    let remap = |v: &mut Vec<u32>| {
        *v = v
            .iter()
            .map(|&f| new_index[f as usize])
            .filter(|&x| x != u32::MAX)
            .collect();
    };
    for a in &mut task.actions {
        debug_assert!(a.pre.iter().all(|&f| keep[f as usize]));
        remap(&mut a.pre);
        remap(&mut a.pre_neg);
        remap(&mut a.add);
        remap(&mut a.del);
    }
    remap(&mut task.init);
    remap(&mut task.goal);
    remap(&mut task.goal_neg);
    task.mutex_groups.remap(&new_index);
    task.facts = facts;
}

/// Keeps the first of actions with identical preconditions and effects.
fn remove_duplicates(task: &mut GroundTask) {
    type Body = (Vec<u32>, Vec<u32>, Vec<u32>, Vec<u32>);
    let mut seen: FxHashSet<Body> = FxHashSet::default();
    let before = task.actions.len();
    task.actions.retain(|a| {
        seen.insert((
            a.pre.clone(),
            a.pre_neg.clone(),
            a.add.clone(),
            a.del.clone(),
        ))
    });
    task.stats.duplicate_actions_removed = before - task.actions.len();
}

fn name_of(task: &LiftedTask, k: &[u32]) -> String {
    task.atom_name(&crate::pddl::GroundAtom {
        predicate: k[0],
        args: k[1..].to_vec(),
    })
}
