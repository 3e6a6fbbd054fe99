//! The memory of one thread's local searches.
//!
//! A generation runs tens of local searches per thread, most of them a few dozen expansions
//! on a subspace of a few dozen actions. Building a restricted view, its hFF, a successor
//! generator and a state registry for each, and freeing them after, cost more than the
//! search on the paper's tasks. A `LocalWorkspace` keeps all of that memory between the
//! searches of a thread: each search rebuilds its view and heuristic in the buffers the
//! previous one left ([`SearchTask::restricted_in`], [`FfHeuristic::new_in`],
//! [`SearchMemory`]), so a search allocates only for what it returns.
//!
//! It also holds what growth (`growth.rs`) explores over *every* action — the complete view's
//! relaxed exploration and successor generator, built on first use — and the scratch of the
//! conflict test. Nothing in it changes a search's result: only capacity carries over.
//!
//! Threads come and go with each generation's parallel loop, so the memory outlives them in a
//! [`WorkspacePool`] of the island context: a pooled workspace takes a set of buffers when
//! it starts and puts it back when dropped.

use super::guidance::RelaxedPlanMarks;
use crate::heuristic::{Combine, FfHeuristic, FfParts, RelaxedExploration};
use crate::search::successor::SuccessorGenerator;
use crate::search::{SearchMemory, SearchTask, ViewParts};
use std::sync::Mutex;

/// The reusable memory of the local searches on one thread (see the module header).
pub struct LocalWorkspace<'v> {
    view: &'v SearchTask<'v>,
    exploration: Option<RelaxedExploration<'v>>,
    marks: RelaxedPlanMarks,
    successors: Option<SuccessorGenerator>,
    applicable: Vec<u32>,
    pub(super) local: LocalParts,
    /// Where `local` goes back when the workspace is dropped.
    pool: Option<&'v WorkspacePool>,
}

/// Buffers of finished workspaces, for the next ones (see the module header).
#[derive(Default)]
pub struct WorkspacePool(Mutex<Vec<LocalParts>>);

/// What a local search builds and drops per subspace, kept between searches.
#[derive(Default)]
pub struct LocalParts {
    pub view: ViewParts,
    pub ff: FfParts,
    pub search: SearchMemory,
    /// The conflict test's (fact, needing action) pairs and deleting actions.
    pub needs: Vec<(u32, u32)>,
    pub deleters: Vec<u32>,
}

impl<'v> LocalWorkspace<'v> {
    /// `view` must hold every action of the task: growth explores over all of them.
    ///
    /// ```
    /// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground, search::SearchTask};
    /// use plahx_core::plahx::{local_search, LocalLimits, LocalWorkspace};
    /// use plahx_core::search::SharedBound;
    /// # let d = SourceFile::new("d", "(define (domain d) (:predicates (at ?x) (link ?x ?y)) (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y)) :effect (and (at ?y) (not (at ?x)))))");
    /// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:objects a b c) (:init (at a) (link a b) (link b c)) (:goal (at c)))");
    /// let g = ground(&parse_task(&d, &p).unwrap().0);
    /// let view = SearchTask::new(&g);
    /// let mut workspace = LocalWorkspace::new(&view);
    /// let limits = LocalLimits { expansions: 100, time: None, cancel: Default::default(),
    ///     observe_conflicts: true, algorithm: Default::default(), grow: true };
    /// let all: Vec<u32> = (0..g.actions.len() as u32).collect();
    /// let first = local_search(&g, &all, &SharedBound::unbounded(), &limits, &mut workspace);
    /// let again = local_search(&g, &all, &SharedBound::unbounded(), &limits, &mut workspace);
    /// // The second search runs in the first one's memory and finds the same.
    /// assert_eq!((&first.plan, &first.events, &first.wanted), (&again.plan, &again.events, &again.wanted));
    /// assert_eq!(first.stats.expanded, again.stats.expanded);
    /// ```
    pub fn new(view: &'v SearchTask<'v>) -> LocalWorkspace<'v> {
        assert!(view.is_complete(), "growth explores over every action");
        LocalWorkspace {
            view,
            exploration: None,
            marks: RelaxedPlanMarks::default(),
            successors: None,
            applicable: Vec::new(),
            local: LocalParts::default(),
            pool: None,
        }
    }

    /// As [`new`](Self::new), in buffers from `pool`, which get them back on drop.
    ///
    /// ```
    /// # use plahx_core::{pddl::{parse_task, SourceFile}, ground::ground, search::SearchTask};
    /// use plahx_core::plahx::workspace::{LocalWorkspace, WorkspacePool};
    /// # let d = SourceFile::new("d", "(define (domain d) (:predicates (p)) (:action a :parameters () :precondition () :effect (p)))");
    /// # let p = SourceFile::new("p", "(define (problem p) (:domain d) (:init) (:goal (p)))");
    /// let g = ground(&parse_task(&d, &p).unwrap().0);
    /// let view = SearchTask::new(&g);
    /// let pool = WorkspacePool::default();
    /// drop((LocalWorkspace::pooled(&view, &pool), LocalWorkspace::pooled(&view, &pool)));
    /// assert_eq!(pool.len(), 2);
    /// let _reused = LocalWorkspace::pooled(&view, &pool);
    /// assert_eq!(pool.len(), 1);
    /// ```
    pub fn pooled(view: &'v SearchTask<'v>, pool: &'v WorkspacePool) -> LocalWorkspace<'v> {
        let mut workspace = LocalWorkspace::new(view);
        workspace.local = pool.take();
        workspace.pool = Some(pool);
        workspace
    }

    /// The complete view's hadd exploration and the relaxed-plan marks.
    pub(super) fn exploration(&mut self) -> (&mut RelaxedExploration<'v>, &mut RelaxedPlanMarks) {
        let view = self.view;
        let exploration = self
            .exploration
            .get_or_insert_with(|| RelaxedExploration::new(view, Combine::Sum));
        (exploration, &mut self.marks)
    }

    /// The complete view, its successor generator and a buffer for applicable actions.
    pub(super) fn successors(&mut self) -> (&SearchTask<'v>, &SuccessorGenerator, &mut Vec<u32>) {
        let view = self.view;
        let successors = self
            .successors
            .get_or_insert_with(|| SuccessorGenerator::new(view));
        (view, successors, &mut self.applicable)
    }
}

impl Drop for LocalWorkspace<'_> {
    fn drop(&mut self) {
        if let Some(pool) = self.pool {
            pool.put(std::mem::take(&mut self.local));
        }
    }
}

impl WorkspacePool {
    /// How many sets of buffers wait for a workspace.
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn take(&self) -> LocalParts {
        self.lock().pop().unwrap_or_default()
    }

    fn put(&self, parts: LocalParts) {
        self.lock().push(parts);
    }

    /// The pool holds only buffers: one a panicking thread left is as good as any.
    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<LocalParts>> {
        self.0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// hFF on `view` in `parts`' memory (the search returns it with `FfHeuristic::into_parts`).
pub(super) fn ff_in<'t>(view: &'t SearchTask<'t>, parts: &mut LocalParts) -> FfHeuristic<'t> {
    FfHeuristic::new_in(view, std::mem::take(&mut parts.ff))
}
