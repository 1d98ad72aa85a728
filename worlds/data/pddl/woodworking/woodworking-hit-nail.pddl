; woodworking-hit-nail: Drive the nail at least 5 mm into the block, with a hammer built from two of the objects.
; The parts stand for the objects of worlds/data/scenarios/woodworking-hit-nail.json, in order:
;   obj0 = beans_tin
;   obj1 = disc_small
;   obj2 = metal_square
;   obj3 = purple_block
;   obj4 = screwdriver_small
;   obj5 = wood_long_endPoint
;   obj6 = wood_wheel
;   obj7 = yellow_foam
(define (problem woodworking-hit-nail)
  (:domain woodworking)
  (:objects
    nail1 - nail
    wood-block - block
    obj0 obj1 obj2 obj3 obj4 obj5 obj6 obj7 - cons-part)
  (:init
    (proud nail1 wood-block))
  (:goal (driven nail1 wood-block)))
