; toolsmith's woodworking domain, written for its simulated world (worlds/props: nail, screw).
; The robot has no hammer and no screwdriver; it builds one from two parts on the table with
; join-<tool> ?x ?y, where ?x is the action part and ?y the handle (grasp part). The tool-use
; actions are exactly those the world checks in physics: hit drives a nail (nail_depth_mm) and
; screw turns a slotted screw (screw_turn_deg). Either fastens the block (the adaptability
; task adapt-fasten: a hammer or a screwdriver, whichever the objects allow).
(define (domain woodworking)
  (:requirements :strips :typing :equality :negative-preconditions)
  (:types
    cons-part fastener block - object
    nail screw - fastener)
  (:predicates
    (has-hammer)
    (has-screwdriver)
    (attached ?x - cons-part ?y - cons-part)
    (proud ?f - fastener ?b - block)
    (driven ?n - nail ?b - block)
    (turned ?s - screw ?b - block)
    (fastened ?b - block))

  (:action join-hit
    :parameters (?x - cons-part ?y - cons-part)
    :precondition (and (not (= ?x ?y)) (not (has-hammer)))
    :effect (and (has-hammer) (attached ?x ?y)))

  (:action join-screw
    :parameters (?x - cons-part ?y - cons-part)
    :precondition (and (not (= ?x ?y)) (not (has-screwdriver)))
    :effect (and (has-screwdriver) (attached ?x ?y)))

  (:action hit
    :parameters (?n - nail ?b - block)
    :precondition (and (has-hammer) (proud ?n ?b))
    :effect (and (driven ?n ?b) (fastened ?b) (not (proud ?n ?b))))

  (:action screw
    :parameters (?s - screw ?b - block)
    :precondition (and (has-screwdriver) (proud ?s ?b))
    :effect (and (turned ?s ?b) (fastened ?b) (not (proud ?s ?b)))))
