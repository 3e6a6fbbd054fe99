//! "Fewer facts to write": where the domain's invariants determine a fact (a clear block, an
//! empty hand), Z may leave it out and [`FactCompletion::complete`] adds it back before the
//! checked task is planned.
//!
//! The invariants are found mechanically by `plahx-core`'s lifted invariant synthesis (the
//! mutex groups Fast Downward's translator finds), never listed per domain. Its
//! `ground::completion::open_instances` lists the instances of count-preserving invariants that
//! a partial state leaves empty, each with the atoms that could fill it; an instance with one
//! candidate determines that atom. [`FactCompletion`] holds a domain's invariants and uses
//! them both ways:
//! - [`FactCompletion::complete`] fills determined atoms into a task's initial state, one at a
//!   time until nothing more is determined (an added atom may settle another instance);
//! - [`FactCompletion::omit`] drops, greedily, every initial atom that completion restores, so
//!   the demonstrations show the model the short Z it may write.

use crate::demos::Demonstration;
use plahx_core::abstraction::{self, Abstraction};
use plahx_core::ground::completion::open_instances;
use plahx_core::ground::invariants::{synthesize, Invariant, DEFAULT_CANDIDATE_LIMIT};
use plahx_core::pddl::{DomainModel, GroundAtom, LiftedTask, SourceFile};
use std::collections::HashSet;

/// A domain's invariants, for completing and shortening initial states.
#[derive(Clone, Debug)]
pub struct FactCompletion {
    invariants: Vec<Invariant>,
}

impl FactCompletion {
    /// Synthesises the invariants of `domain` (cheap: the analysis is on the action schemas).
    pub fn new(domain: &DomainModel) -> FactCompletion {
        FactCompletion {
            invariants: synthesize(domain, DEFAULT_CANDIDATE_LIMIT).invariants,
        }
    }

    /// The atoms completion adds to `init`, in the order it adds them.
    fn determined(&self, task: &LiftedTask, init: &[GroundAtom]) -> Vec<GroundAtom> {
        let mut state = init.to_vec();
        let mut added = Vec::new();
        loop {
            let open = open_instances(task, &self.invariants, &state);
            let Some(atom) = open
                .into_iter()
                .find(|o| o.candidates.len() == 1)
                .map(|o| o.candidates[0].clone())
            else {
                return added;
            };
            state.push(atom.clone());
            added.push(atom);
        }
    }

    /// Adds the determined atoms to `task`'s initial state; returns how many.
    ///
    /// ```
    /// use plahx_core::abstraction;
    /// use plahx_core::pddl::SourceFile;
    /// use plahx_translate::facts::FactCompletion;
    /// let blocks = plahx_domains::Domain::Blocks.model();
    /// // Nothing said about the hand or which blocks are clear.
    /// let z = SourceFile::new("z", "(:objects a b - block)\n(:init (on a b) (ontable b))\n(:goal (on b a))");
    /// let mut task = abstraction::check(blocks, &z).unwrap().0;
    /// let added = FactCompletion::new(blocks).complete(&mut task);
    /// assert_eq!(added, 2);
    /// let names: Vec<String> = task.init.iter().map(|a| task.atom_name(a)).collect();
    /// assert!(names.contains(&"(handempty)".to_string()) && names.contains(&"(clear a)".to_string()));
    /// ```
    pub fn complete(&self, task: &mut LiftedTask) -> usize {
        let added = self.determined(task, &task.init);
        let n = added.len();
        task.init.extend(added);
        n
    }

    /// `task` with every initial atom left out that [`complete`](Self::complete) restores
    /// exactly (greedy, in the task's order).
    pub fn omit(&self, task: &LiftedTask) -> LiftedTask {
        let full: HashSet<&GroundAtom> = task.init.iter().collect();
        let mut kept = task.init.clone();
        for atom in &task.init {
            let Some(i) = kept.iter().position(|a| a == atom) else {
                continue;
            };
            let mut trial = kept.clone();
            trial.remove(i);
            let restored = self.determined(task, &trial);
            let same = trial.len() + restored.len() == full.len()
                && trial.iter().chain(&restored).all(|a| full.contains(a));
            if same {
                kept = trial;
            }
        }
        let mut short = task.clone();
        short.init = kept;
        short
    }

    /// The text of a checked Z with the determined facts left out (a demonstration's z_i), or
    /// `None` when it has none to leave out or does not check.
    pub fn omit_text(&self, domain: &DomainModel, z: &str) -> Option<String> {
        let (task, _) = abstraction::check(domain, &SourceFile::new("demonstration", z)).ok()?;
        let short = self.omit(&task);
        (short.init.len() < task.init.len()).then(|| Abstraction::from_task(&short).to_string())
    }

    /// The demonstrations with their determined facts left out, or `None` when none has one
    /// (the invariants settle nothing in this domain's demonstrations). The prompt then stays
    /// the plain one: telling the model it may leave facts out costs tokens and, with no
    /// demonstration doing so, teaches nothing.
    pub fn shorten(
        &self,
        domain: &DomainModel,
        shots: &[Demonstration],
    ) -> Option<Vec<Demonstration>> {
        let short: Vec<Option<String>> =
            shots.iter().map(|d| self.omit_text(domain, &d.z)).collect();
        short.iter().any(Option::is_some).then(|| {
            shots
                .iter()
                .zip(short)
                .map(|(d, z)| Demonstration {
                    z: z.unwrap_or_else(|| d.z.clone()),
                    ..d.clone()
                })
                .collect()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plahx_domains::generate::candidate;
    use plahx_domains::Domain;

    /// The generated tasks among the first 20 candidates of `d` (seed 7): Z's text and its
    /// checked task.
    fn generated(d: Domain) -> Vec<(String, LiftedTask)> {
        (0..20)
            .filter_map(|k| candidate(d, 7, k).unwrap())
            .map(|inst| {
                let z = inst.abstraction.to_string();
                let task = abstraction::check(d.model(), &SourceFile::new("z", &z))
                    .unwrap()
                    .0;
                (z, task)
            })
            .collect()
    }

    /// For generated tasks of every paper domain: the short Z is no longer, it checks, and
    /// completing it gives back exactly the full initial state.
    #[test]
    fn omitted_facts_are_restored_exactly_on_generated_tasks() {
        let mut shortened = 0;
        for d in Domain::ALL {
            let fc = FactCompletion::new(d.model());
            for (k, (z, task)) in generated(d).into_iter().enumerate() {
                let short_text = fc.omit_text(d.model(), &z).unwrap_or_else(|| z.clone());
                assert!(short_text.len() <= z.len(), "{d}: {short_text}");
                let mut short = abstraction::check(d.model(), &SourceFile::new("s", &short_text))
                    .unwrap()
                    .0;
                if short.init.len() < task.init.len() {
                    shortened += 1;
                }
                fc.complete(&mut short);
                let full: HashSet<String> = task.init.iter().map(|a| task.atom_name(a)).collect();
                let back: HashSet<String> = short.init.iter().map(|a| short.atom_name(a)).collect();
                assert_eq!(back, full, "{d} #{k}");
            }
        }
        assert!(shortened > 0, "no task had a determined fact");
    }

    /// Grippers' hand is settled only through the place of each item (a room, the hand, or in
    /// front of a door), an invariant with a three-place part; a door nothing blocks through
    /// `(blocking * ?d *) | (unblocked ?d)`.
    #[test]
    fn grippers_may_leave_out_the_empty_hand() {
        let d = Domain::Grippers;
        let fc = FactCompletion::new(d.model());
        let mut shortened = 0;
        for (k, (z, task)) in generated(d).into_iter().enumerate() {
            let names =
                |t: &LiftedTask| -> Vec<String> { t.init.iter().map(|a| t.atom_name(a)).collect() };
            if !names(&task).contains(&"(handempty)".to_string()) {
                continue;
            }
            let short = fc.omit(&task);
            let kept = names(&short);
            assert!(!kept.contains(&"(handempty)".to_string()), "#{k}: {z}");
            assert!(
                !kept.iter().any(|a| a.starts_with("(unblocked ")),
                "#{k}: {z}"
            );
            shortened += 1;
        }
        assert!(shortened > 0, "no generated task starts with an empty hand");
    }

    /// The demonstrations change, and the prompt gets its licence, only where a fact is
    /// settled: in Blocks, not in Rearrangement (a block's place is the table or one of
    /// several bowls).
    #[test]
    fn only_domains_with_settled_facts_shorten_their_demonstrations() {
        for (d, settles) in [(Domain::Blocks, true), (Domain::Rearrangement, false)] {
            let target = crate::TargetDomain::builtin(d);
            let shots = crate::demos::train_split(&target, 6, &Default::default()).unwrap();
            let short = FactCompletion::new(d.model()).shorten(d.model(), &shots);
            assert_eq!(short.is_some(), settles, "{d}");
            if let Some(short) = short {
                assert_eq!(short.len(), shots.len());
                assert!(short
                    .iter()
                    .zip(&shots)
                    .all(|(s, o)| s.z.len() <= o.z.len()));
            }
        }
    }

    /// A complete state gains nothing.
    #[test]
    fn a_complete_state_gains_nothing() {
        let d = Domain::Blocks;
        let inst = (0..50).find_map(|k| candidate(d, 3, k).unwrap()).unwrap();
        let z = inst.abstraction.to_string();
        let mut task = abstraction::check(d.model(), &SourceFile::new("z", &z))
            .unwrap()
            .0;
        assert_eq!(FactCompletion::new(d.model()).complete(&mut task), 0);
    }
}
