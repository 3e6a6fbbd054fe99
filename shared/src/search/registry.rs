//! The state registry: every state a search has seen, stored once, packed, and numbered.
//!
//! A state over |F| facts is a bitset of `words = ⌈|F|/64⌉` 64-bit words. All states live
//! back to back in one `Vec<u64>` arena, so state `id` occupies
//! `arena[id·words .. (id+1)·words]`: no allocation per state, and per-state search data
//! (g, h, parent) lives in parallel arrays indexed by the same id. A `hashbrown::HashTable`
//! holds only the 4-byte ids; hashing and equality read the words from the arena, so the table
//! costs ~5 bytes per state and the state itself is never copied into it.
//!
//! This is Fast Downward's `StateRegistry` design with STRIPS bitsets instead of packed
//! multi-valued variables.

use hashbrown::HashTable;

/// A packed state: one bit per fact.
pub type PackedState = [u64];

/// Whether fact `f` holds in a packed state.
#[inline(always)]
pub fn holds(state: &PackedState, f: u32) -> bool {
    (state[(f >> 6) as usize] >> (f & 63)) & 1 == 1
}

/// Sets fact `f`.
#[inline(always)]
pub fn set(state: &mut PackedState, f: u32) {
    state[(f >> 6) as usize] |= 1u64 << (f & 63);
}

/// Clears fact `f`.
#[inline(always)]
pub fn clear(state: &mut PackedState, f: u32) {
    state[(f >> 6) as usize] &= !(1u64 << (f & 63));
}

/// Number of words for `facts` facts (at least one, so every state has a slot).
pub fn words_for(facts: usize) -> usize {
    facts.div_ceil(64).max(1)
}

/// Packs a fact list into a fresh bitset.
///
/// ```
/// use plahx_core::search::registry::{pack, holds};
/// let s = pack(&[0, 3, 70], 2);
/// assert!(holds(&s, 70) && holds(&s, 3) && !holds(&s, 4));
/// ```
pub fn pack(facts: &[u32], words: usize) -> Vec<u64> {
    let mut s = vec![0u64; words];
    for &f in facts {
        set(&mut s, f);
    }
    s
}

/// The facts of a packed state, ascending.
pub fn unpack(state: &PackedState) -> Vec<u32> {
    let mut out = Vec::new();
    for (w, &word) in state.iter().enumerate() {
        let mut bits = word;
        while bits != 0 {
            out.push((w as u32) * 64 + bits.trailing_zeros());
            bits &= bits - 1;
        }
    }
    out
}

#[inline]
fn hash_words(s: &[u64]) -> u64 {
    let mut h: u64 = 0x243F_6A88_85A3_08D3;
    for &w in s {
        h = (h ^ w).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^= h >> 32;
    }
    h ^ (h >> 29)
}

/// Interning table of packed states.
///
/// ```
/// use plahx_core::search::registry::StateRegistry;
/// let mut r = StateRegistry::new(1);
/// assert_eq!(r.insert(&[0b101]), (0, true));
/// assert_eq!(r.insert(&[0b100]), (1, true));
/// assert_eq!(r.insert(&[0b101]), (0, false));
/// assert_eq!(r.get(1), &[0b100]);
/// ```
#[derive(Default)]
pub struct StateRegistry {
    words: usize,
    arena: Vec<u64>,
    table: HashTable<u32>,
}

impl StateRegistry {
    pub fn new(words: usize) -> StateRegistry {
        StateRegistry {
            words,
            arena: Vec::new(),
            table: HashTable::new(),
        }
    }

    /// Words per state.
    /// Forgets every state and switches to states of `words` words, keeping the capacity.
    pub fn reset(&mut self, words: usize) {
        self.words = words;
        self.arena.clear();
        self.table.clear();
    }

    pub fn words(&self) -> usize {
        self.words
    }

    /// Number of distinct states registered.
    pub fn len(&self) -> usize {
        self.arena.len() / self.words.max(1)
    }

    pub fn is_empty(&self) -> bool {
        self.arena.is_empty()
    }

    /// The packed state with this id.
    #[inline]
    pub fn get(&self, id: u32) -> &PackedState {
        let i = id as usize * self.words;
        &self.arena[i..i + self.words]
    }

    /// Looks a state up without inserting it.
    pub fn find(&self, state: &PackedState) -> Option<u32> {
        let (words, arena) = (self.words, &self.arena);
        self.table
            .find(hash_words(state), |&id| {
                let i = id as usize * words;
                &arena[i..i + words] == state
            })
            .copied()
    }

    /// Returns the id of `state` and whether it was new.
    #[inline]
    pub fn insert(&mut self, state: &PackedState) -> (u32, bool) {
        debug_assert_eq!(state.len(), self.words);
        let words = self.words;
        let hash = hash_words(state);
        let arena = &self.arena;
        let entry = self.table.entry(
            hash,
            |&id| {
                let i = id as usize * words;
                &arena[i..i + words] == state
            },
            |&id| {
                let i = id as usize * words;
                hash_words(&arena[i..i + words])
            },
        );
        match entry {
            hashbrown::hash_table::Entry::Occupied(o) => (*o.get(), false),
            hashbrown::hash_table::Entry::Vacant(v) => {
                let id = (self.arena.len() / words) as u32;
                v.insert(id);
                self.arena.extend_from_slice(state);
                (id, true)
            }
        }
    }

    /// Bytes held by the arena and the table.
    pub fn bytes(&self) -> usize {
        self.arena.capacity() * 8 + self.table.capacity() * 5
    }
}
