; PLAHX benchmark domain "Rearrangement" (the paper's Allocation; Ravens put-block-in-bowl, as
; in SayCanPay).
;
; Coloured blocks start on the table; coloured bowls are fixed. The goal "put the X blocks in
; Y bowls" asks that every X block be in *some* Y bowl, which STRIPS expresses by tracking the
; colour of the bowl a block is in: the goal is (in-colour b Y) for every X block b. A bowl
; holds any number of blocks: the episodes stack a second block into a bowl that already
; holds one, and count it as placed.
;
; Predicates
;   (on-table ?b)        block ?b is on the table
;   (in ?b ?w)           block ?b is in bowl ?w
;   (in-colour ?b ?c)    block ?b is in a bowl of colour ?c
;   (bowl-colour ?w ?c)  bowl ?w has colour ?c (static)
;
; Oracle steps map 1:1: "put X block N in Y bowl M." is (put X-block-N Y-bowl-M Y) when the
; block is on the table and (move X-block-N <its bowl> <colour> Y-bowl-M Y) when it is in a
; bowl. The simulator's oracle retries a put that failed physically (the step's observation
; is empty) or moves a block on to another bowl; symbolically every step succeeds, so a retry
; into the same bowl is a `move` that changes nothing.
(define (domain rearrangement)
  (:requirements :strips :typing)
  (:types block bowl colour)
  (:predicates
    (on-table ?b - block)
    (in ?b - block ?w - bowl)
    (in-colour ?b - block ?c - colour)
    (bowl-colour ?w - bowl ?c - colour))

  (:action put
    :parameters (?b - block ?w - bowl ?c - colour)
    :precondition (and (on-table ?b) (bowl-colour ?w ?c))
    :effect (and (in ?b ?w) (in-colour ?b ?c) (not (on-table ?b))))

  (:action move
    :parameters (?b - block ?from - bowl ?fc - colour ?to - bowl ?tc - colour)
    :precondition (and (in ?b ?from) (bowl-colour ?from ?fc) (bowl-colour ?to ?tc))
    :effect (and (not (in ?b ?from)) (not (in-colour ?b ?fc)) (in ?b ?to) (in-colour ?b ?tc))))
