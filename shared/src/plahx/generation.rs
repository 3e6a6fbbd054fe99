//! One island generation held open between [`Island::open`](super::Island::open) and
//! [`Island::close`](super::Island::close): the members' verdicts and the local searches the
//! generation needs.
//!
//! Each search is a [`SearchJob`]: a subspace and a bound, nothing of the island's state. Its
//! result depends only on the job, the task and the run's budgets (the clock and `cancel`
//! aside, which make a result `interrupted`, never different), so it may run on any thread of
//! any process that holds the task. A cluster worker whose own searches are done borrows
//! unstarted ones from a busier worker this way, and the generation still ends exactly as in
//! one process.

use super::config::{BoundSharing, ConflictMode, Variation};
use super::island::IslandContext;
use super::local::{local_search, Fitness, LocalLimits, LocalResult};
use super::signal::{GenerationStep, IslandId};
use super::widening::Widening;
use super::workspace::LocalWorkspace;
use crate::search::SharedBound;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// One local search of a generation, self-contained.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SearchJob {
    pub island: IslandId,
    pub generation: u32,
    /// Its position among the island's searches of the generation.
    pub index: u32,
    /// A^(i) ∪ critical, ascending global action indices.
    pub subspace: Vec<u32>,
    /// f_global at the start of the generation.
    pub bound: u32,
    /// The island's width (`widening.rs`), which scales the expansion budget.
    pub widening: Widening,
    /// The member has no plan yet and looks for a first one as before f_global existed,
    /// without the bound ([`PlahxConfig::keep_seeking`](super::PlahxConfig::keep_seeking)).
    pub seeking: bool,
}

impl SearchJob {
    /// Searches the job's subspace under its bound with the run's budgets.
    pub fn run(
        &self,
        ctx: &IslandContext,
        deadline: Option<Instant>,
        growth: &mut LocalWorkspace,
    ) -> LocalResult {
        // A seeking member searches as every member does before the first plan, at ∞: hFF
        // overestimates, and g + h ≥ f_global would prune the paths to the cheaper plans a
        // first search finds in a small subspace.
        let at = if self.seeking { u32::MAX } else { self.bound };
        let own;
        let bound = match ctx.config.bound_sharing {
            BoundSharing::Immediate if !self.seeking => {
                ctx.live_bound.offer(self.bound);
                &ctx.live_bound
            }
            _ => {
                own = SharedBound::new(at);
                &own
            }
        };
        let limits = LocalLimits {
            expansions: self.widening.budget(&ctx.budgets, at),
            time: deadline.map(|d| d.saturating_duration_since(Instant::now())),
            cancel: ctx.cancel.clone(),
            observe_conflicts: ctx.config.conflicts == ConflictMode::Search,
            algorithm: ctx.config.local_search.algorithm(at, self.index),
            grow: ctx.config.variation == Variation::Directed,
        };
        local_search(ctx.task, &self.subspace, bound, &limits, growth)
    }
}

/// The result of a [`SearchJob`] that ran somewhere else, addressed to its island.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchOutcome {
    pub island: IslandId,
    pub generation: u32,
    pub index: u32,
    /// `None`: not run (the run was stopping there).
    pub result: Option<LocalResult>,
}

/// How one member got its fitness this generation.
#[derive(Clone, Copy, Debug)]
pub(super) enum Verdict {
    /// Searched: index into the generation's searches.
    Searched(usize),
    /// A subspace searched for an earlier member of this generation.
    Duplicate(usize),
    /// Answered by the memo entry under this key.
    Memo(Fitness, u64),
    Skipped,
}

/// An island's generation between deciding its searches and taking in their results.
#[derive(Debug)]
pub struct OpenGeneration {
    pub(super) step: GenerationStep,
    pub(super) deadline: Option<Instant>,
    pub(super) verdicts: Vec<Verdict>,
    /// The memo key of each search's subspace.
    pub(super) keys: Vec<u64>,
    jobs: Vec<SearchJob>,
    /// The first search (in order) that returned a plan at LM-cut(s_I); `usize::MAX`: none.
    proven_at: AtomicUsize,
}

impl OpenGeneration {
    pub(super) fn new(
        step: &GenerationStep,
        verdicts: Vec<Verdict>,
        keys: Vec<u64>,
        jobs: Vec<SearchJob>,
    ) -> OpenGeneration {
        OpenGeneration {
            step: step.clone(),
            deadline: step.time_left.map(|t| Instant::now() + t),
            verdicts,
            keys,
            jobs,
            proven_at: AtomicUsize::new(usize::MAX),
        }
    }

    /// The searches this generation needs, in order.
    pub fn jobs(&self) -> &[SearchJob] {
        &self.jobs
    }

    /// When the run's clock runs out, if it has a limit.
    pub fn deadline(&self) -> Option<Instant> {
        self.deadline
    }

    /// Whether search `j` is still worth running: the run is not stopping, and no earlier
    /// search proved the optimum. A plan at LM-cut(s_I) is optimal, so later searches cannot
    /// improve on it; only searches after the first proving one (in order) are dropped, so
    /// the outcome does not depend on how threads or workers interleave.
    pub fn wanted(&self, ctx: &IslandContext, j: usize) -> bool {
        !ctx.stopping(self.deadline) && j <= self.proven_at.load(Ordering::Relaxed)
    }

    /// Runs search `j` here, unless it is no longer [`wanted`](Self::wanted).
    pub fn search(
        &self,
        ctx: &IslandContext,
        j: usize,
        growth: &mut LocalWorkspace,
    ) -> Option<LocalResult> {
        if !self.wanted(ctx, j) {
            return None;
        }
        let r = self.jobs[j].run(ctx, self.deadline, growth);
        self.note(ctx, j, &r);
        Some(r)
    }

    /// Takes note of search `j`'s result, wherever it ran (a proof of the optimum).
    pub fn note(&self, ctx: &IslandContext, j: usize, r: &LocalResult) {
        if let (Some(lb), Some((_, cost))) = (ctx.proven_optimum(), &r.plan) {
            if *cost <= lb {
                self.proven_at.fetch_min(j, Ordering::Relaxed);
            }
        }
    }

    /// Runs every search here, on the current rayon pool when the context says so.
    pub fn run_all(&self, ctx: &IslandContext) -> Vec<Option<LocalResult>> {
        let n = self.jobs.len();
        if ctx.parallel {
            (0..n)
                .into_par_iter()
                .map_init(|| ctx.workspace(), |growth, j| self.search(ctx, j, growth))
                .collect()
        } else {
            let mut growth = ctx.workspace();
            (0..n).map(|j| self.search(ctx, j, &mut growth)).collect()
        }
    }

    /// The first search that proved the optimum, if one did.
    pub(super) fn proven_at(&self) -> Option<usize> {
        Some(self.proven_at.load(Ordering::Relaxed)).filter(|&j| j != usize::MAX)
    }
}
