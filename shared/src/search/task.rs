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
    /// Rows `0..n` given by `row`, in one allocation per array (sizes are summed first).
    pub fn from_fn<'a>(n: usize, row: impl Fn(usize) -> &'a [u32]) -> Rows {
        let mut rows = Rows::default();
        rows.refill(n, row);
        rows
    }

    /// Rows `0..n` given by `row`, in this value's buffers (sizes are summed first).
    pub fn refill<'a>(&mut self, n: usize, row: impl Fn(usize) -> &'a [u32]) {
        let total: usize = (0..n).map(|i| row(i).len()).sum();
        self.offsets.clear();
        self.offsets.reserve(n + 1);
        self.data.clear();
        self.data.reserve(total);
        self.offsets.push(0);
        for i in 0..n {
            // Rows are a few entries: a copy loop beats a call to memmove.
            self.data.extend(row(i).iter().copied());
            self.offsets.push(self.data.len() as u32);
        }
    }

    /// The transpose of `n_sources` rows given by `source`: row `t` of the result lists, in
    /// ascending order, every source whose row holds `t`. Two counting passes, no per-row
    /// allocation (search views and heuristics are built once per local search).
    ///
    /// ```
    /// use plahx_core::search::task::Rows;
    /// let rows: [&[u32]; 3] = [&[1, 2], &[2], &[]];
    /// let pre = Rows::from_fn(3, |a| rows[a]);
    /// let of = Rows::transposed(3, pre.len(), |a| pre.row(a));
    /// assert_eq!((of.row(0), of.row(1), of.row(2)), (&[][..], &[0][..], &[0, 1][..]));
    /// ```
    pub fn transposed<'a>(
        n_targets: usize,
        n_sources: usize,
        source: impl Fn(usize) -> &'a [u32],
    ) -> Rows {
        let mut rows = Rows::default();
        rows.transpose_into(n_targets, n_sources, source);
        rows
    }

    /// As [`transposed`](Self::transposed), in this value's buffers.
    pub fn transpose_into<'a>(
        &mut self,
        n_targets: usize,
        n_sources: usize,
        source: impl Fn(usize) -> &'a [u32],
    ) {
        // Counted two places up, the prefix sums leave offsets[t + 1] at the start of row t:
        // the cursor that filling row t advances to its end, which is offsets[t + 1]'s value.
        let Rows { offsets, data } = self;
        offsets.clear();
        offsets.resize(n_targets + 2, 0);
        for s in 0..n_sources {
            for &t in source(s) {
                offsets[t as usize + 2] += 1;
            }
        }
        for i in 2..offsets.len() {
            offsets[i] += offsets[i - 1];
        }
        data.clear();
        data.resize(offsets[n_targets + 1] as usize, 0);
        for s in 0..n_sources {
            for &t in source(s) {
                let cursor = &mut offsets[t as usize + 1];
                data[*cursor as usize] = s as u32;
                *cursor += 1;
            }
        }
        offsets.truncate(n_targets + 1);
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
        // SAFETY: offsets are monotone and end at data.len() (see `from_fn`); i + 1 is a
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

/// What a [`SearchTask`] owns, without the ground task it views.
#[derive(Default)]
pub struct ViewParts {
    actions: Vec<u32>,
    pre: Rows,
    pre_neg: Rows,
    add: Rows,
    del: Rows,
    cost: Vec<u32>,
}

/// A ground task prepared for search.
pub struct SearchTask<'g> {
    ground: &'g GroundTask,
    /// The view's actions (local → global) and their rows, in local indices.
    parts: ViewParts,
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
        SearchTask::restricted_in(ground, subset, ViewParts::default())
    }

    /// As [`restricted`](Self::restricted), in the memory of an earlier view
    /// ([`into_parts`](Self::into_parts)): a thread that builds one view per local search
    /// allocates only when a subspace outgrows the earlier ones.
    pub fn restricted_in(
        ground: &'g GroundTask,
        subset: &[u32],
        mut parts: ViewParts,
    ) -> SearchTask<'g> {
        let ViewParts {
            actions,
            pre,
            pre_neg,
            add,
            del,
            cost,
        } = &mut parts;
        actions.clear();
        actions.extend_from_slice(subset);
        actions.sort_unstable();
        actions.dedup();
        let at = |k: usize| &ground.actions[actions[k] as usize];
        let n = actions.len();
        pre.refill(n, |k| &at(k).pre);
        pre_neg.refill(n, |k| &at(k).pre_neg);
        add.refill(n, |k| &at(k).add);
        del.refill(n, |k| &at(k).del);
        cost.clear();
        cost.extend((0..n).map(|k| at(k).cost));
        let has_negative_preconditions = (0..n).any(|k| !at(k).pre_neg.is_empty());
        SearchTask {
            ground,
            parts,
            has_negative_preconditions,
            words: words_for(ground.facts.len()),
        }
    }

    /// The view's memory, for [`restricted_in`](Self::restricted_in).
    pub fn into_parts(self) -> ViewParts {
        self.parts
    }

    pub fn ground(&self) -> &'g GroundTask {
        self.ground
    }

    pub fn num_actions(&self) -> usize {
        self.parts.actions.len()
    }

    pub fn num_facts(&self) -> usize {
        self.ground.facts.len()
    }

    /// Whether this view holds every action of the ground task.
    pub fn is_complete(&self) -> bool {
        self.parts.actions.len() == self.ground.actions.len()
    }

    /// Words per packed state.
    pub fn words(&self) -> usize {
        self.words
    }

    #[inline(always)]
    pub fn pre(&self, a: usize) -> &[u32] {
        self.parts.pre.row(a)
    }

    #[inline(always)]
    pub fn add(&self, a: usize) -> &[u32] {
        self.parts.add.row(a)
    }

    #[inline(always)]
    pub fn del(&self, a: usize) -> &[u32] {
        self.parts.del.row(a)
    }

    #[inline(always)]
    pub fn pre_neg(&self, a: usize) -> &[u32] {
        self.parts.pre_neg.row(a)
    }

    #[inline(always)]
    pub fn cost(&self, a: usize) -> u32 {
        self.parts.cost[a]
    }

    /// The ground-task index of local action `a`.
    #[inline]
    pub fn global_action(&self, a: usize) -> u32 {
        self.parts.actions[a]
    }

    /// Local indices → global indices.
    pub fn global_actions(&self) -> &[u32] {
        &self.parts.actions
    }

    pub fn initial_state(&self) -> Vec<u64> {
        pack(&self.ground.init, self.words)
    }

    /// s_I written into `state` (resized to [`words`](Self::words)).
    pub fn initial_state_into(&self, state: &mut Vec<u64>) {
        state.clear();
        state.resize(self.words, 0);
        for &f in &self.ground.init {
            set(state, f);
        }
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
