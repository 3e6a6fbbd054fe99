//! Successor generation without testing every action in every state.
//!
//! Each action is filed under one *trigger* fact among its preconditions: the one that the
//! fewest actions share, so buckets stay small (in Blocks, `(on a b)` triggers only
//! `unstack a b`, while `handempty` would trigger half the task). Generating successors of a
//! state then walks only the state's true trigger facts (word-wise `state & trigger_mask`) and
//! checks the remaining preconditions of the actions in those buckets. Actions without
//! preconditions sit in an always-checked list. The generator writes into a caller-owned
//! buffer: no allocation per state.

use super::registry::{holds, PackedState};
use super::task::SearchTask;

#[derive(Default)]
pub struct SuccessorGenerator {
    always: Vec<u32>,
    offsets: Vec<u32>,
    bucket: Vec<u32>,
    trigger_mask: Vec<u64>,
    /// Scratch of [`rebuild`](Self::rebuild): per fact, how many actions need it; per action,
    /// its trigger fact.
    usage: Vec<u32>,
    trigger: Vec<u32>,
}

impl SuccessorGenerator {
    pub fn new(task: &SearchTask) -> SuccessorGenerator {
        let mut generator = SuccessorGenerator::default();
        generator.rebuild(task);
        generator
    }

    /// Rebuilds the generator for `task` in place, reusing its buffers (a thread running
    /// many local searches builds one generator per search).
    pub fn rebuild(&mut self, task: &SearchTask) {
        let n_facts = task.num_facts();
        let SuccessorGenerator {
            always,
            offsets,
            bucket,
            trigger_mask,
            usage,
            trigger,
        } = self;
        refill(usage, n_facts, 0);
        for a in 0..task.num_actions() {
            for &f in task.pre(a) {
                usage[f as usize] += 1;
            }
        }
        always.clear();
        refill(trigger, task.num_actions(), u32::MAX);
        refill(offsets, n_facts + 1, 0);
        for (a, t) in trigger.iter_mut().enumerate() {
            match task.pre(a).iter().min_by_key(|&&f| (usage[f as usize], f)) {
                Some(&f) => {
                    *t = f;
                    offsets[f as usize + 1] += 1;
                }
                None => always.push(a as u32),
            }
        }
        for i in 1..offsets.len() {
            offsets[i] += offsets[i - 1];
        }
        // `usage` becomes each bucket's fill position.
        usage.copy_from_slice(&offsets[..n_facts]);
        refill(bucket, task.num_actions() - always.len(), 0);
        refill(trigger_mask, task.words(), 0);
        for (a, &t) in trigger.iter().enumerate() {
            if t != u32::MAX {
                bucket[usage[t as usize] as usize] = a as u32;
                usage[t as usize] += 1;
                trigger_mask[(t >> 6) as usize] |= 1 << (t & 63);
            }
        }
    }

    /// Writes the (local) indices of the actions applicable in `state` into `out`.
    #[inline]
    pub fn applicable(&self, task: &SearchTask, state: &PackedState, out: &mut Vec<u32>) {
        out.clear();
        for &a in &self.always {
            if task.is_applicable(a as usize, state) {
                out.push(a);
            }
        }
        for (w, (&s, &m)) in state.iter().zip(&self.trigger_mask).enumerate() {
            let mut bits = s & m;
            while bits != 0 {
                let f = (w as u32) * 64 + bits.trailing_zeros();
                bits &= bits - 1;
                let (lo, hi) = (self.offsets[f as usize], self.offsets[f as usize + 1]);
                for &a in &self.bucket[lo as usize..hi as usize] {
                    if task.is_applicable_given(a as usize, state, f) {
                        out.push(a);
                    }
                }
            }
        }
        debug_assert!(out
            .iter()
            .all(|&a| task.pre(a as usize).iter().all(|&f| holds(state, f))));
    }
}

/// `v` as `n` copies of `value`, in its own capacity.
fn refill<T: Copy>(v: &mut Vec<T>, n: usize, value: T) {
    v.clear();
    v.resize(n, value);
}
