//! The search-time view of a ground task, optionally restricted to a subset of its actions.
//!
//! Preconditions and effects are stored in flat compressed-row arrays (one `offsets` and one
//! `data` vector per list kind) instead of a `Vec` per action, so the inner loops read
//! contiguous memory. A restricted view keeps the ground task's fact numbering (states stay
//! comparable across views, which the population search relies on) and renumbers actions
//! locally; [`SearchTask::global_action`] maps back.

use super::registry::{clear, holds, pack, set, words_for, PackedState};
use crate::ground::GroundTask;

/// Compressed rows: row `i` is `data[offsets[i]..offsets[i+1]]`.
#[derive(Clone, Debug, Default)]
pub struct Rows {
    offsets: Vec<u32>,
    data: Vec<u32>,
}

impl Rows {
    pub fn from_rows<'a>(rows: impl Iterator<Item = &'a [u32]>) -> Rows {
        let mut r = Rows {
            offsets: vec![0],
            data: Vec::new(),
        };
        for row in rows {
            r.data.extend_from_slice(row);
            r.offsets.push(r.data.len() as u32);
        }
        r
    }

    #[inline(always)]
    pub fn row(&self, i: usize) -> &[u32] {
        &self.data[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// As [`row`](Self::row) for an index known to be in range.
    ///
    /// # Safety
    /// `i < self.len()`.
    #[inline(always)]
    pub unsafe fn row_unchecked(&self, i: usize) -> &[u32] {
        debug_assert!(i < self.len());
        // SAFETY: offsets are monotone and end at data.len() (see `from_rows`); i + 1 is a
        // valid offset index by the caller's contract.
        unsafe {
            let lo = *self.offsets.get_unchecked(i) as usize;
            let hi = *self.offsets.get_unchecked(i + 1) as usize;
            self.data.get_unchecked(lo..hi)
        }
    }

    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A ground task prepared for search.
pub struct SearchTask<'g> {
    ground: &'g GroundTask,
    actions: Vec<u32>,
    pre: Rows,
    pre_neg: Rows,
    add: Rows,
    del: Rows,
    cost: Vec<u32>,
    words: usize,
    has_negative_preconditions: bool,
}

impl<'g> SearchTask<'g> {
    /// All actions of the ground task.
    pub fn new(ground: &'g GroundTask) -> SearchTask<'g> {
        let all: Vec<u32> = (0..ground.actions.len() as u32).collect();
        SearchTask::restricted(ground, &all)
    }

    /// Only the listed actions (global indices; duplicates are ignored).
    ///
    /// ```
    /// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground, search::SearchTask};
    /// # let d = SourceFile::new("d", "(define (domain d) (:predicates (p ?x) (q ?x)) (:action a :parameters (?x) :precondition (p ?x) :effect (q ?x)))");
    /// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects o1 o2) (:init (p o1) (p o2)) (:goal (and (q o1) (q o2))))");
    /// let g = ground(&parse_task(&d, &p).unwrap().0);
    /// let view = SearchTask::restricted(&g, &[1]);
    /// assert_eq!(view.num_actions(), 1);
    /// assert_eq!(g.actions[view.global_action(0) as usize].name, "(a o2)");
    /// ```
    pub fn restricted(ground: &'g GroundTask, subset: &[u32]) -> SearchTask<'g> {
        let mut actions: Vec<u32> = subset.to_vec();
        actions.sort_unstable();
        actions.dedup();
        let a = |i: &u32| &ground.actions[*i as usize];
        SearchTask {
            ground,
            pre: Rows::from_rows(actions.iter().map(|i| a(i).pre.as_slice())),
            pre_neg: Rows::from_rows(actions.iter().map(|i| a(i).pre_neg.as_slice())),
            add: Rows::from_rows(actions.iter().map(|i| a(i).add.as_slice())),
            del: Rows::from_rows(actions.iter().map(|i| a(i).del.as_slice())),
            cost: actions.iter().map(|i| a(i).cost).collect(),
            has_negative_preconditions: actions.iter().any(|i| !a(i).pre_neg.is_empty()),
            words: words_for(ground.facts.len()),
            actions,
        }
    }

    pub fn ground(&self) -> &'g GroundTask {
        self.ground
    }

    pub fn num_actions(&self) -> usize {
        self.actions.len()
    }

    pub fn num_facts(&self) -> usize {
        self.ground.facts.len()
    }

    /// Whether this view holds every action of the ground task.
    pub fn is_complete(&self) -> bool {
        self.actions.len() == self.ground.actions.len()
    }

    /// Words per packed state.
    pub fn words(&self) -> usize {
        self.words
    }

    #[inline(always)]
    pub fn pre(&self, a: usize) -> &[u32] {
        self.pre.row(a)
    }

    #[inline(always)]
    pub fn add(&self, a: usize) -> &[u32] {
        self.add.row(a)
    }

    #[inline(always)]
    pub fn del(&self, a: usize) -> &[u32] {
        self.del.row(a)
    }

    #[inline(always)]
    pub fn pre_neg(&self, a: usize) -> &[u32] {
        self.pre_neg.row(a)
    }

    #[inline(always)]
    pub fn cost(&self, a: usize) -> u32 {
        self.cost[a]
    }

    /// The ground-task index of local action `a`.
    #[inline]
    pub fn global_action(&self, a: usize) -> u32 {
        self.actions[a]
    }

    /// Local indices → global indices.
    pub fn global_actions(&self) -> &[u32] {
        &self.actions
    }

    pub fn initial_state(&self) -> Vec<u64> {
        pack(&self.ground.init, self.words)
    }

    #[inline]
    pub fn is_goal(&self, state: &PackedState) -> bool {
        self.ground.unsolvable.is_none()
            && self.ground.goal.iter().all(|&f| holds(state, f))
            && self.ground.goal_neg.iter().all(|&f| !holds(state, f))
    }

    #[inline(always)]
    pub fn is_applicable(&self, a: usize, state: &PackedState) -> bool {
        self.pre(a).iter().all(|&f| holds(state, f))
            && (!self.has_negative_preconditions
                || self.pre_neg(a).iter().all(|&f| !holds(state, f)))
    }

    /// As [`is_applicable`](Self::is_applicable) when fact `known` is already known true.
    #[inline(always)]
    pub fn is_applicable_given(&self, a: usize, state: &PackedState, known: u32) -> bool {
        self.pre(a).iter().all(|&f| f == known || holds(state, f))
            && (!self.has_negative_preconditions
                || self.pre_neg(a).iter().all(|&f| !holds(state, f)))
    }

    /// Writes the successor of `state` under `a` into `out` (same length).
    #[inline(always)]
    pub fn apply_into(&self, a: usize, state: &PackedState, out: &mut PackedState) {
        out.copy_from_slice(state);
        for &f in self.del(a) {
            clear(out, f);
        }
        for &f in self.add(a) {
            set(out, f);
        }
    }
}
