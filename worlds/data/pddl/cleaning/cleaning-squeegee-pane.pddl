; cleaning-squeegee-pane: Wipe at least 60% of the dirt off the pane, with a squeegee built from two of the objects.
; The parts stand for the objects of worlds/data/scenarios/cleaning-squeegee-pane.json, in order:
;   obj0 = beans_tin
;   obj1 = disc
;   obj2 = fork
;   obj3 = gelatin_box
;   obj4 = purple_block
;   obj5 = screwdriver_large
;   obj6 = steel_bowl
;   obj7 = white_bread
;   obj8 = wood_wheel
;   obj9 = yellow_foam
(define (problem cleaning-squeegee-pane)
  (:domain cleaning)
  (:objects
    window - pane
    obj0 obj1 obj2 obj3 obj4 obj5 obj6 obj7 obj8 obj9 - cons-part)
  (:init
    (dirty window))
  (:goal (clean window)))
