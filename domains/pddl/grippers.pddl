; PLAHX benchmark domain "Grippers" (BabyAI pickup, as in SayCanPay).
;
; Rooms joined by doors; keys, balls and boxes lie in rooms; the agent carries one item at a
; time. A locked door opens with a key of the door's colour, and not while an item stands in
; front of it ("The X is blocking the door"). The episodes never name a movement step: the
; agent walks implicitly to any room it can reach through unlocked doors. So the state keeps
; the set of reachable rooms, not the agent's cell, and unlocking a door makes the room behind
; it reachable. The episodes name no door colour either: it is implied by the keys (see the
; importer, which assigns each locked door the colour of the key that opens it).
;
; Predicates
;   (reachable ?r)          the agent can walk to room ?r (it starts in one)
;   (at ?o ?r)              item ?o lies in room ?r
;   (blocking ?o ?d ?r)     item ?o stands in room ?r in front of door ?d
;   (unblocked ?d)          no item stands in front of door ?d
;   (holding ?o)            the agent carries item ?o
;   (handempty)             the agent carries nothing
;   (locked ?d)             door ?d is locked
;   (connects ?d ?r1 ?r2)   door ?d joins room ?r1 to room ?r2 (static, both directions)
;   (key-colour ?k ?c)      key ?k has colour ?c (static)
;   (door-colour ?d ?c)     door ?d has colour ?c (static)
;   (wanted ?o)             item ?o fits a goal that accepts any of several items (static)
;   (picked-wanted)         the agent has picked up a wanted item and said so
;
; Goals. "pick up the purple box" names one item: the goal is (holding purple-box). "pick up a
; box" with several boxes accepts any of them (BabyAI writes "a" exactly then, and its verifier
; accepts every matching object): Z marks each with (wanted ?o) and the goal is
; (picked-wanted), which the goal action done-picking-up adds once the agent holds one. STRIPS
; has no disjunctive goal; this compilation keeps the domain STRIPS and the goal a conjunction.
;
; Oracle steps map 1:1:
;   "pick up X Y"      (pick-up X-Y <its room>), or (pick-up-blocker X-Y <door> <room>) when
;                      the item is blocking a door
;   "toggle X door"    (toggle <door> <key held> X <reachable side> <other side>)
;   "drop Y in void"   (drop <item held> <the room the agent is in>): the item lies there,
;                      free, and can be picked up again (episodes do so)
;   "done picking up"  ends the episode: (done-picking-up <item held>) when the goal accepts
;                      any wanted item, no action when it names one
(define (domain grippers)
  (:requirements :strips :typing)
  (:types room door colour item - object
          key ball box - item)
  (:predicates
    (reachable ?r - room)
    (at ?o - item ?r - room)
    (blocking ?o - item ?d - door ?r - room)
    (unblocked ?d - door)
    (holding ?o - item)
    (handempty)
    (locked ?d - door)
    (connects ?d - door ?r1 - room ?r2 - room)
    (key-colour ?k - key ?c - colour)
    (door-colour ?d - door ?c - colour)
    (wanted ?o - item)
    (picked-wanted))

  (:action pick-up
    :parameters (?o - item ?r - room)
    :precondition (and (at ?o ?r) (reachable ?r) (handempty))
    :effect (and (holding ?o) (not (at ?o ?r)) (not (handempty))))

  (:action pick-up-blocker
    :parameters (?o - item ?d - door ?r - room)
    :precondition (and (blocking ?o ?d ?r) (reachable ?r) (handempty))
    :effect (and (holding ?o) (unblocked ?d) (not (blocking ?o ?d ?r)) (not (handempty))))

  (:action drop
    :parameters (?o - item ?r - room)
    :precondition (and (holding ?o) (reachable ?r))
    :effect (and (at ?o ?r) (handempty) (not (holding ?o))))

  (:action toggle
    :parameters (?d - door ?k - key ?c - colour ?from - room ?to - room)
    :precondition (and (holding ?k) (key-colour ?k ?c) (door-colour ?d ?c) (locked ?d)
                       (unblocked ?d) (connects ?d ?from ?to) (reachable ?from))
    :effect (and (reachable ?to) (not (locked ?d))))

  (:action done-picking-up
    :parameters (?o - item)
    :precondition (and (holding ?o) (wanted ?o))
    :effect (picked-wanted)))
