; toolsmith's cooking domain, written for its simulated world (worlds/props: pan, pot).
; The robot has no spatula and no ladle; it builds one from two parts on the table with
; join-<tool> ?x ?y, where ?x is the action part and ?y the handle (grasp part). The tool-use
; actions are exactly those the world checks in physics: flip turns the egg (a pancake-like
; disc) over in the pan (pancake_normal_z, pancake_in_pan) and scoop carries food from the pot
; to the bowl (spheres_in_bowl). Either readies the meal (the adaptability task adapt-cook: a
; spatula or a ladle, whichever the objects allow).
(define (domain cooking)
  (:requirements :strips :typing :equality :negative-preconditions)
  (:types
    cons-part food container - object
    pan pot bowl - container)
  (:predicates
    (has-spatula)
    (has-ladle)
    (attached ?x - cons-part ?y - cons-part)
    (in ?f - food ?c - container)
    (flipped ?f - food)
    (meal-ready))

  (:action join-flip
    :parameters (?x - cons-part ?y - cons-part)
    :precondition (and (not (= ?x ?y)) (not (has-spatula)))
    :effect (and (has-spatula) (attached ?x ?y)))

  (:action join-scoop
    :parameters (?x - cons-part ?y - cons-part)
    :precondition (and (not (= ?x ?y)) (not (has-ladle)))
    :effect (and (has-ladle) (attached ?x ?y)))

  (:action flip
    :parameters (?f - food ?p - pan)
    :precondition (and (has-spatula) (in ?f ?p) (not (flipped ?f)))
    :effect (and (flipped ?f) (meal-ready)))

  (:action scoop
    :parameters (?f - food ?from - pot ?to - bowl)
    :precondition (and (has-ladle) (in ?f ?from))
    :effect (and (in ?f ?to) (meal-ready) (not (in ?f ?from)))))
