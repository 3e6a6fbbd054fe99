//! "Fewer facts to write": where the domain's invariants determine a fact (a clear block, an
//! empty hand), Z may leave it out and a [`FactCompletion`] adds it back before checking.
//!
//! The invariants must be found mechanically (mutex groups, as Fast Downward's translator
//! finds them), not listed per domain. That analysis is being built in `plahx-core` on another
//! branch; this module is the seam it will plug into. Until then the only implementation is
//! [`Pending`], which completes nothing, and `complete_facts = true` is refused by
//! [`crate::TranslateConfig::check`].

use plahx_core::abstraction::Abstraction;
use plahx_core::pddl::DomainModel;

/// Adds the facts of `z` that the domain's invariants determine; returns how many it added.
pub trait FactCompletion: Send + Sync {
    /// Completes `z` in place.
    fn complete(&self, domain: &DomainModel, z: &mut Abstraction) -> usize;
}

/// The placeholder until the invariant analysis lands: adds nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct Pending;

impl FactCompletion for Pending {
    fn complete(&self, _domain: &DomainModel, _z: &mut Abstraction) -> usize {
        0
    }
}
