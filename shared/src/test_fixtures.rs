//! Small tasks written for the unit tests of several modules.

/// A typed delivery domain: a van drives between places and carries parcels.
pub const LOGISTICS: &str = "(define (domain post) (:requirements :strips :typing)
  (:types place parcel van)
  (:predicates (at ?v - van ?p - place) (road ?a ?b - place) (in ?x - parcel ?v - van) (lies ?x - parcel ?p - place))
  (:action drive :parameters (?v - van ?a ?b - place) :precondition (and (at ?v ?a) (road ?a ?b))
     :effect (and (at ?v ?b) (not (at ?v ?a))))
  (:action load :parameters (?x - parcel ?v - van ?p - place) :precondition (and (at ?v ?p) (lies ?x ?p))
     :effect (and (in ?x ?v) (not (lies ?x ?p))))
  (:action unload :parameters (?x - parcel ?v - van ?p - place) :precondition (and (at ?v ?p) (in ?x ?v))
     :effect (and (lies ?x ?p) (not (in ?x ?v)))))";

/// Places a–d in a line, parcel x at a, y at c, the van at a; `goal` is a list of literals.
pub fn logistics_problem(goal: &str) -> String {
    format!(
        "(define (problem p) (:domain post) (:objects a b c d - place x y - parcel v - van)
          (:init (at v a) (road a b) (road b a) (road b c) (road c b) (road c d) (road d c) (lies x a) (lies y c))
          (:goal (and {goal})))"
    )
}
