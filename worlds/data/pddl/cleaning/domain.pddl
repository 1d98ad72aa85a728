; toolsmith's cleaning domain, written for its simulated world (worlds/props: rake_zone, pane).
; The robot has no rake and no squeegee; it builds one from two parts on the table with
; join-<tool> ?x ?y, where ?x is the action part and ?y the handle (grasp part). The tool-use
; actions are exactly those the world checks in physics: rake pulls scattered items into a zone
; (items_in_zone) and squeegee wipes the dirt off a pane (dirt_wiped_fraction). Either tidies
; up (the adaptability task adapt-clean: a rake or a squeegee, whichever the objects allow).
(define (domain cleaning)
  (:requirements :strips :typing :equality :negative-preconditions)
  (:types cons-part items zone pane - object)
  (:predicates
    (has-rake)
    (has-squeegee)
    (attached ?x - cons-part ?y - cons-part)
    (scattered ?i - items)
    (gathered ?i - items ?z - zone)
    (dirty ?w - pane)
    (clean ?w - pane)
    (tidied))

  (:action join-rake
    :parameters (?x - cons-part ?y - cons-part)
    :precondition (and (not (= ?x ?y)) (not (has-rake)))
    :effect (and (has-rake) (attached ?x ?y)))

  (:action join-squeegee
    :parameters (?x - cons-part ?y - cons-part)
    :precondition (and (not (= ?x ?y)) (not (has-squeegee)))
    :effect (and (has-squeegee) (attached ?x ?y)))

  (:action rake
    :parameters (?i - items ?z - zone)
    :precondition (and (has-rake) (scattered ?i))
    :effect (and (gathered ?i ?z) (tidied) (not (scattered ?i))))

  (:action squeegee
    :parameters (?w - pane)
    :precondition (and (has-squeegee) (dirty ?w))
    :effect (and (clean ?w) (tidied) (not (dirty ?w)))))
