; PLAHX benchmark domain "Hanoi" (Ravens towers-of-hanoi-seq, as in SayCanPay).
;
; Disks named by colour on numbered rods. A disk rests on a rod or on a larger disk; only a
; clear disk moves, and only onto a clear place it is smaller than.
;
; Predicates
;   (on ?d ?p)       disk ?d rests directly on place ?p (a rod or a disk). The episodes'
;                    "X disk in rod N" is (on X rodN); "X disk on top of Y disk" is (on X Y).
;   (clear ?p)       nothing rests on place ?p
;   (smaller ?d ?p)  disk ?d may rest on place ?p: every disk is smaller than every rod, and,
;                    as Ravens sizes its disks by the initial stacking order, a disk is smaller
;                    than each disk below it in the initial tower (static)
;
; Oracle steps map 1:1: "put X disk in rod N." is (move X <what X rests on> <top of rod N>),
; the top of rod N being its highest disk or the rod itself when empty. The one exception is
; a step that puts a disk on the rod whose top it already is (a retry after the simulator
; dropped the disk back): it changes nothing and maps to no action (1:0).
(define (domain hanoi)
  (:requirements :strips :typing)
  (:types place - object
          disk rod - place)
  (:predicates
    (on ?d - disk ?p - place)
    (clear ?p - place)
    (smaller ?d - disk ?p - place))

  (:action move
    :parameters (?d - disk ?from - place ?to - place)
    :precondition (and (on ?d ?from) (clear ?d) (clear ?to) (smaller ?d ?to))
    :effect (and (on ?d ?to) (clear ?from) (not (on ?d ?from)) (not (clear ?to)))))
