; toolsmith's own cooking domain for the embedded default: make fried eggs.
; The robot has no spatula; it may build one (join-flip) or a ladle (join-scoop) from two parts:
; ?part is the action part, ?handle the grasp part.
(define (domain kitchen)
  (:requirements :strips :typing :equality)
  (:types food place vessel part)
  (:predicates
    (stored ?f - food ?p - place)
    (holding ?f - food)
    (inside ?f - food ?v - vessel)
    (vacant ?v - vessel)
    (hot ?v - vessel)
    (stove ?v - vessel)
    (cracked ?f - food)
    (whisked ?f - food)
    (set-underside ?f - food)
    (cooked ?f - food)
    (served ?f - food ?v - vessel)
    (plate ?v - vessel)
    (has-spatula)
    (has-ladle))

  (:action take
    :parameters (?f - food ?p - place)
    :precondition (stored ?f ?p)
    :effect (and (holding ?f) (not (stored ?f ?p))))

  (:action crack
    :parameters (?f - food ?v - vessel)
    :precondition (and (holding ?f) (vacant ?v))
    :effect (and (cracked ?f) (inside ?f ?v) (not (holding ?f)) (not (vacant ?v))))

  (:action whisk
    :parameters (?f - food ?v - vessel)
    :precondition (and (cracked ?f) (inside ?f ?v))
    :effect (whisked ?f))

  (:action heat
    :parameters (?v - vessel)
    :precondition (and (stove ?v) (vacant ?v))
    :effect (hot ?v))

  (:action pour
    :parameters (?f - food ?from - vessel ?to - vessel)
    :precondition (and (whisked ?f) (inside ?f ?from) (hot ?to) (vacant ?to))
    :effect (and (inside ?f ?to) (not (inside ?f ?from)) (vacant ?from) (not (vacant ?to))
                 (set-underside ?f)))

  (:action flip
    :parameters (?f - food ?v - vessel)
    :precondition (and (has-spatula) (set-underside ?f) (inside ?f ?v) (stove ?v))
    :effect (cooked ?f))

  (:action ladle-out
    :parameters (?f - food ?from - vessel ?to - vessel)
    :precondition (and (has-ladle) (inside ?f ?from) (plate ?to) (vacant ?to))
    :effect (and (inside ?f ?to) (not (inside ?f ?from)) (vacant ?from) (not (vacant ?to))))

  (:action serve
    :parameters (?f - food ?from - vessel ?to - vessel)
    :precondition (and (cooked ?f) (has-spatula) (inside ?f ?from) (plate ?to) (vacant ?to))
    :effect (and (served ?f ?to) (inside ?f ?to) (not (inside ?f ?from)) (not (vacant ?to))))

  (:action join-flip
    :parameters (?part - part ?handle - part)
    :precondition (not (= ?part ?handle))
    :effect (has-spatula))

  (:action join-scoop
    :parameters (?part - part ?handle - part)
    :precondition (not (= ?part ?handle))
    :effect (has-ladle)))
