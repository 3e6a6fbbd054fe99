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
;
; Oracle steps map 1:1:
;   "pick up X Y"      (pick-up X-Y <its room>), or (pick-up-blocker X-Y <door> <room>) when
;                      the item is blocking a door
;   "toggle X door"    (toggle <door> <key held> X <reachable side> <other side>)
;   "drop Y in void"   (drop <item held> <the room the agent is in>): the item lies there,
;                      free, and can be picked up again (episodes do so)
;   "done picking up"  ends the episode; it is not an action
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
    (door-colour ?d - door ?c - colour))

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
    :effect (and (reachable ?to) (not (locked ?d)))))
