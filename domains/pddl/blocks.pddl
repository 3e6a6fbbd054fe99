; PLAHX benchmark domain "Blocks" (the paper's Blocks World, Appendix A).
;
; Coloured blocks, a table and one arm with the four classic operators. The colour of a
; block is part of the natural-language task only ("Stack 2 rose blocks." names the blocks
; b1, b2 in the observation), so no predicate here mentions colour: the abstraction Z needs
; nothing the operators do not read.
;
; Predicates
;   (on ?x ?y)    block ?x sits directly on block ?y
;   (ontable ?x)  block ?x sits directly on the table
;   (clear ?x)    nothing is on block ?x and the arm does not hold it
;   (holding ?x)  the arm holds block ?x
;   (handempty)   the arm holds nothing
;
; The operator and predicate names are those of PlanBench's and IPC's blocksworld, so their
; plans read directly against this domain.
(define (domain blocks)
  (:requirements :strips :typing)
  (:types block)
  (:predicates
    (on ?x - block ?y - block)
    (ontable ?x - block)
    (clear ?x - block)
    (holding ?x - block)
    (handempty))

  (:action pick-up
    :parameters (?x - block)
    :precondition (and (clear ?x) (ontable ?x) (handempty))
    :effect (and (holding ?x) (not (ontable ?x)) (not (clear ?x)) (not (handempty))))

  (:action put-down
    :parameters (?x - block)
    :precondition (holding ?x)
    :effect (and (ontable ?x) (clear ?x) (handempty) (not (holding ?x))))

  (:action stack
    :parameters (?x - block ?y - block)
    :precondition (and (holding ?x) (clear ?y))
    :effect (and (on ?x ?y) (clear ?x) (handempty) (not (holding ?x)) (not (clear ?y))))

  (:action unstack
    :parameters (?x - block ?y - block)
    :precondition (and (on ?x ?y) (clear ?x) (handempty))
    :effect (and (holding ?x) (clear ?y) (not (on ?x ?y)) (not (clear ?x)) (not (handempty)))))
