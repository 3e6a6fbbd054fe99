//! The unstarted searches of this worker's open step, shared by the job thread, whose pool
//! takes them from the front, and the session, which lends some from the back when the
//! coordinator asks on behalf of an idle worker (`Steal`). Lent searches are remembered by
//! thief until their results return, so that a lost thief's share can be run here instead.
//!
//! A `Steal` can overtake the step it is about (the coordinator sends the step first, but
//! the job thread opens it a little later): it is then deferred, and answered when that
//! step opens.

use plahx_core::plahx::{IslandId, SearchJob};
use plahx_proto::v1::{self, worker_message::Body as W};
use std::collections::VecDeque;
use std::sync::Mutex;
use std::time::Instant;

/// Where a search sits in the open step: (the island's position in the step, the search's
/// index among the island's).
pub type Slot = (usize, usize);

/// The open step's unstarted and lent searches (empty between steps).
#[derive(Default)]
pub struct Lender {
    queue: Mutex<Queue>,
}

#[derive(Default)]
struct Queue {
    /// The open step's generation; `None` between steps.
    generation: Option<u32>,
    deadline: Option<Instant>,
    pending: VecDeque<(Slot, SearchJob)>,
    lent: Vec<(Slot, SearchJob, String)>,
    /// The generation of the last step closed.
    last_closed: Option<u32>,
    /// Steals for a step not open yet: (generation, thief).
    deferred: Vec<(u32, String)>,
}

/// Searches lent to one thief.
#[derive(Default)]
pub struct Loan {
    pub searches: Vec<SearchJob>,
    /// When the run's clock runs out, if it has a limit.
    pub deadline: Option<Instant>,
}

impl Lender {
    fn queue(&self) -> std::sync::MutexGuard<'_, Queue> {
        self.queue.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Opens a step of `generation` whose searches, in run order, are `searches`; gives the
    /// steals that waited for it (answer each with [`lend`](Self::lend)).
    pub fn open(
        &self,
        generation: u32,
        searches: Vec<(Slot, SearchJob)>,
        deadline: Option<Instant>,
    ) -> Vec<(u32, String)> {
        let mut q = self.queue();
        q.generation = Some(generation);
        q.deadline = deadline;
        q.pending = searches.into();
        q.lent.clear();
        std::mem::take(&mut q.deferred)
    }

    /// Ends the step: nothing is left to run or lend.
    pub fn close(&self) {
        let mut q = self.queue();
        q.last_closed = q.generation.take().or(q.last_closed);
        q.pending.clear();
        q.lent.clear();
    }

    /// The next search to run here.
    pub fn next(&self) -> Option<Slot> {
        self.queue().pending.pop_front().map(|(slot, _)| slot)
    }

    /// Lends `thief` the last quarter (rounded up) of the unstarted searches of `generation`:
    /// this worker keeps the searches it would reach first, and the thief comes back for more
    /// rather than hold a large share it may be slow on (borrowed searches are not lent on).
    /// `None`: that step is not open yet; the steal is deferred until it is.
    pub fn lend(&self, generation: u32, thief: &str) -> Option<Loan> {
        let mut q = self.queue();
        let later = q.generation.is_none() && q.last_closed.is_none_or(|c| c < generation);
        if later {
            q.deferred.push((generation, thief.to_string()));
            return None;
        }
        let mut searches = Vec::new();
        if q.generation == Some(generation) {
            let n = q.pending.len().div_ceil(4);
            let at = q.pending.len() - n;
            for (slot, job) in q.pending.split_off(at) {
                searches.push(job.clone());
                q.lent.push((slot, job, thief.to_string()));
            }
        }
        Some(Loan {
            searches,
            deadline: q.deadline,
        })
    }

    /// Forgets the loan of each returned search; gives the slot of each that was lent and
    /// is still open (a result may also come for a search reclaimed meanwhile).
    pub fn returned(&self, generation: u32, searches: &[(IslandId, u32)]) -> Vec<Option<Slot>> {
        let mut q = self.queue();
        if q.generation != Some(generation) {
            return vec![None; searches.len()];
        }
        searches
            .iter()
            .map(|&(island, index)| {
                let at = q
                    .lent
                    .iter()
                    .position(|(_, j, _)| j.island == island && j.index == index)?;
                Some(q.lent.swap_remove(at).0)
            })
            .collect()
    }

    /// Puts the searches lent to `thief` back at the front; how many.
    pub fn reclaim(&self, thief: &str) -> usize {
        self.reclaim_where(|t| t == thief)
    }

    /// Puts every lent search back at the front; how many.
    pub fn reclaim_all(&self) -> usize {
        self.reclaim_where(|_| true)
    }

    fn reclaim_where(&self, of: impl Fn(&str) -> bool) -> usize {
        let mut q = self.queue();
        let (back, keep): (Vec<_>, Vec<_>) = q.lent.drain(..).partition(|(_, _, t)| of(t));
        q.lent = keep;
        let n = back.len();
        for (slot, job, _) in back.into_iter().rev() {
            q.pending.push_front((slot, job));
        }
        n
    }
}

/// The answer to a `Steal` of `thief` for `generation` of `job`.
pub fn lend_message(job: &str, generation: u32, thief: &str, loan: Loan) -> v1::WorkerMessage {
    let time_left_ms = loan
        .deadline
        .map(|d| d.saturating_duration_since(Instant::now()).as_millis() as u64);
    let searches = if loan.searches.is_empty() {
        Vec::new()
    } else {
        postcard::to_allocvec(&loan.searches).expect("searches serialise")
    };
    v1::WorkerMessage {
        body: Some(W::Lend(v1::Lend {
            job_id: job.to_string(),
            generation,
            owner: String::new(),
            thief: thief.to_string(),
            searches,
            time_left_ms,
        })),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job(index: u32) -> ((usize, usize), SearchJob) {
        let search = SearchJob {
            island: 7,
            generation: 3,
            index,
            subspace: vec![index],
            bound: u32::MAX,
            widening: Default::default(),
            seeking: false,
        };
        ((0, index as usize), search)
    }

    #[test]
    fn lends_from_the_back_and_takes_a_lost_thiefs_share_back() {
        let lender = Lender::default();
        assert!(
            lender.lend(3, "w3").is_none(),
            "deferred until the step opens"
        );
        let deferred = lender.open(3, (0..5).map(job).collect(), None);
        assert_eq!(deferred, vec![(3, "w3".to_string())]);
        assert_eq!(lender.next(), Some((0, 0)));
        assert!(
            lender.lend(2, "w2").unwrap().searches.is_empty(),
            "another generation"
        );
        let lent = |loan: Option<Loan>| -> Vec<u32> {
            loan.unwrap().searches.iter().map(|s| s.index).collect()
        };
        assert_eq!(lent(lender.lend(3, "w2")), vec![4], "a quarter of 4");
        assert_eq!(
            lent(lender.lend(3, "w2")),
            vec![3],
            "a quarter of 3, rounded up"
        );
        assert_eq!(
            lender.returned(3, &[(7, 4), (7, 9)]),
            vec![Some((0, 4)), None]
        );
        assert_eq!(lender.reclaim("w2"), 1);
        let order: Vec<Slot> = std::iter::from_fn(|| lender.next()).collect();
        assert_eq!(order, vec![(0, 3), (0, 1), (0, 2)]);
        lender.close();
        assert!(lender.lend(3, "w2").unwrap().searches.is_empty(), "closed");
        assert!(lender.lend(4, "w2").is_none(), "the next step");
    }
}
