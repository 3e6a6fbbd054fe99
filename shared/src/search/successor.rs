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

pub struct SuccessorGenerator {
    always: Vec<u32>,
    offsets: Vec<u32>,
    bucket: Vec<u32>,
    trigger_mask: Vec<u64>,
}

impl SuccessorGenerator {
    pub fn new(task: &SearchTask) -> SuccessorGenerator {
        let n_facts = task.num_facts();
        let mut usage = vec![0u32; n_facts];
        for a in 0..task.num_actions() {
            for &f in task.pre(a) {
                usage[f as usize] += 1;
            }
        }
        let mut always = Vec::new();
        let mut trigger = vec![u32::MAX; task.num_actions()];
        let mut counts = vec![0u32; n_facts + 1];
        for (a, t) in trigger.iter_mut().enumerate() {
            match task.pre(a).iter().min_by_key(|&&f| (usage[f as usize], f)) {
                Some(&f) => {
                    *t = f;
                    counts[f as usize + 1] += 1;
                }
                None => always.push(a as u32),
            }
        }
        for i in 1..counts.len() {
            counts[i] += counts[i - 1];
        }
        let offsets = counts.clone();
        let mut fill = counts;
        let mut bucket = vec![0u32; task.num_actions() - always.len()];
        let mut trigger_mask = vec![0u64; task.words()];
        for (a, &t) in trigger.iter().enumerate() {
            if t != u32::MAX {
                bucket[fill[t as usize] as usize] = a as u32;
                fill[t as usize] += 1;
                trigger_mask[(t >> 6) as usize] |= 1 << (t & 63);
            }
        }
        SuccessorGenerator {
            always,
            offsets,
            bucket,
            trigger_mask,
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
