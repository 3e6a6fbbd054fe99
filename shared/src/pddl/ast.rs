//! The syntax tree of a PDDL domain or problem, as written, with a span on every node.
//!
//! This is the *full* tree the parser understands, larger than what the planner supports:
//! disjunction, implication, quantifiers and conditional effects are represented here and
//! refused later, in [`super::model`], where the tree is lowered to STRIPS. Supporting one of
//! them later means writing its lowering, not touching the parser.

use super::source::Span;

/// A lower-cased name with the span it was written at.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Name {
    pub text: String,
    pub span: Span,
}

/// One entry of a typed list: `?x - block`, `a - (either t u)`, or a bare name (type `object`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TypedName {
    pub name: Name,
    /// The alternatives of the type; empty means the root type `object`.
    pub types: Vec<Name>,
}

/// An argument of an atom: a `?variable` or a constant/object name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Term {
    Variable(Name),
    Constant(Name),
}

impl Term {
    pub fn name(&self) -> &Name {
        match self {
            Term::Variable(n) | Term::Constant(n) => n,
        }
    }
}

/// `(predicate term …)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Atom {
    pub predicate: Name,
    pub args: Vec<Term>,
    pub span: Span,
}

/// A goal description (precondition or goal).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Condition {
    And(Vec<Condition>, Span),
    Atom(Atom),
    Equal(Term, Term, Span),
    Not(Box<Condition>, Span),
    Or(Vec<Condition>, Span),
    Imply(Box<Condition>, Box<Condition>, Span),
    Exists(Vec<TypedName>, Box<Condition>, Span),
    Forall(Vec<TypedName>, Box<Condition>, Span),
}

impl Condition {
    pub fn span(&self) -> Span {
        match self {
            Condition::Atom(a) => a.span,
            Condition::And(_, s)
            | Condition::Equal(_, _, s)
            | Condition::Not(_, s)
            | Condition::Or(_, s)
            | Condition::Imply(_, _, s)
            | Condition::Exists(_, _, s)
            | Condition::Forall(_, _, s) => *s,
        }
    }
}

/// An effect description.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Effect {
    And(Vec<Effect>, Span),
    Add(Atom),
    Delete(Atom, Span),
    When(Condition, Box<Effect>, Span),
    Forall(Vec<TypedName>, Box<Effect>, Span),
    /// `(increase …)`, `(assign …)` and the other numeric updates, kept only to be refused.
    Numeric(String, Span),
}

impl Effect {
    pub fn span(&self) -> Span {
        match self {
            Effect::Add(a) => a.span,
            Effect::And(_, s)
            | Effect::Delete(_, s)
            | Effect::When(_, _, s)
            | Effect::Forall(_, _, s)
            | Effect::Numeric(_, s) => *s,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PredicateDecl {
    pub name: Name,
    pub params: Vec<TypedName>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Action {
    pub name: Name,
    pub parameters: Vec<TypedName>,
    pub precondition: Option<Condition>,
    pub effect: Option<Effect>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Domain {
    pub name: Name,
    pub requirements: Vec<Name>,
    /// Each type with its parent(s) in `types` (empty: parent is `object`).
    pub types: Vec<TypedName>,
    pub constants: Vec<TypedName>,
    pub predicates: Vec<PredicateDecl>,
    pub actions: Vec<Action>,
    pub span: Span,
}

/// One fact of `:init`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum InitItem {
    Atom(Atom),
    /// `(not atom)`: redundant under the closed-world assumption; accepted with a warning.
    Negated(Atom, Span),
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Problem {
    pub name: Name,
    pub domain: Name,
    pub requirements: Vec<Name>,
    pub objects: Vec<TypedName>,
    pub init: Vec<InitItem>,
    pub goal: Condition,
    pub span: Span,
}
