//! Search lending's bookkeeping within one generation: which idle worker waits for an answer
//! from which busy one, and which workers had nothing left to lend. The archipelago does the
//! messaging (see the proto's `Idle` … `Reclaim`).

use std::collections::{BTreeMap, BTreeSet};

/// One generation's asks, dry lenders and loans out, and the job's thieves that kept a loan.
#[derive(Debug, Default)]
pub struct Lending {
    /// Thief → the worker asked on its behalf (one ask at a time per thief).
    asked: BTreeMap<String, String>,
    /// Workers that answered with nothing this generation.
    dry: BTreeSet<String>,
    /// Thief → loans forwarded to it this generation and not returned.
    out: BTreeMap<String, usize>,
    /// Thieves that held a loan past a barrier (its owners ran those searches themselves):
    /// they get no more loans in this job.
    withheld: BTreeSet<String>,
}

impl Lending {
    /// A new generation: every worker may lend again. A thief still holding a loan from the
    /// last one is not lent to any more; gives the thieves newly so marked.
    ///
    /// ```
    /// # use plahx_coordinator::lending::Lending;
    /// let mut l = Lending::default();
    /// let owing = [("w1".to_string(), 2)].into_iter().collect();
    /// assert_eq!(l.ask("w2", &owing).as_deref(), Some("w1"));
    /// l.answered("w1", "w2", false);
    /// l.lent("w2");
    /// assert_eq!(l.reset(), ["w2"]);
    /// assert_eq!(l.ask("w2", &owing), None, "w2 never returned its loan");
    /// ```
    pub fn reset(&mut self) -> Vec<String> {
        let kept: Vec<String> = (self.out.iter())
            .filter(|(t, &n)| n > 0 && !self.withheld.contains(*t))
            .map(|(t, _)| t.clone())
            .collect();
        let mut withheld = std::mem::take(&mut self.withheld);
        withheld.extend(kept.iter().cloned());
        *self = Lending {
            withheld,
            ..Lending::default()
        };
        kept
    }

    /// A loan was forwarded to `thief`.
    pub fn lent(&mut self, thief: &str) {
        *self.out.entry(thief.to_string()).or_default() += 1;
    }

    /// `thief` returned a loan.
    pub fn returned(&mut self, thief: &str) {
        if let Some(n) = self.out.get_mut(thief) {
            *n = n.saturating_sub(1);
        }
    }

    /// Whether `thief` kept a loan past a barrier in this job.
    pub fn withheld(&self, thief: &str) -> bool {
        self.withheld.contains(thief)
    }

    /// The worker to ask on behalf of idle `thief`, recorded as asked: of those with islands
    /// still owing a report (`owing`: worker → how many), not dry and not the thief, the one
    /// owing most (ties to the first). `None` while the thief's last ask is unanswered.
    ///
    /// ```
    /// # use plahx_coordinator::lending::Lending;
    /// let mut l = Lending::default();
    /// let owing = [("w1".to_string(), 1), ("w2".to_string(), 3)].into_iter().collect();
    /// assert_eq!(l.ask("w1", &owing).as_deref(), Some("w2"));
    /// assert_eq!(l.ask("w1", &owing), None, "one ask at a time");
    /// l.answered("w2", "w1", true);
    /// assert_eq!(l.ask("w1", &owing), None, "w2 is dry");
    /// ```
    pub fn ask(&mut self, thief: &str, owing: &BTreeMap<String, usize>) -> Option<String> {
        if self.asked.contains_key(thief) || self.withheld.contains(thief) {
            return None;
        }
        let victim = owing
            .iter()
            .filter(|(w, &n)| n > 0 && w.as_str() != thief && !self.dry.contains(*w))
            .max_by(|a, b| a.1.cmp(b.1).then_with(|| b.0.cmp(a.0)))
            .map(|(w, _)| w.clone())?;
        self.asked.insert(thief.to_string(), victim.clone());
        Some(victim)
    }

    /// Whether `owner` is the worker asked on behalf of `thief`.
    pub fn was_asked(&self, owner: &str, thief: &str) -> bool {
        self.asked.get(thief).is_some_and(|v| v == owner)
    }

    /// `owner` answered the ask of `thief`; `empty`: it had nothing left.
    pub fn answered(&mut self, owner: &str, thief: &str, empty: bool) {
        if self.was_asked(owner, thief) {
            self.asked.remove(thief);
        }
        if empty {
            self.dry.insert(owner.to_string());
        }
    }

    /// `worker` was lost: its own ask is dropped; the thieves that waited on it are
    /// returned, to be asked for again.
    pub fn lost(&mut self, worker: &str) -> Vec<String> {
        self.asked.remove(worker);
        self.out.remove(worker);
        self.dry.insert(worker.to_string());
        let waiting: Vec<String> = self
            .asked
            .iter()
            .filter(|(_, v)| v.as_str() == worker)
            .map(|(t, _)| t.clone())
            .collect();
        for t in &waiting {
            self.asked.remove(t);
        }
        waiting
    }
}
