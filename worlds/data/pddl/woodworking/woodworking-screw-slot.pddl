; woodworking-screw-slot: Turn the slotted screw at least 90 degrees, with a screwdriver built from two of the objects.
; The parts stand for the objects of worlds/data/scenarios/woodworking-screw-slot.json, in order:
;   obj0 = coin
;   obj1 = foam_triangle
;   obj2 = gelatin_box
;   obj3 = pliers
;   obj4 = square_cardboard
;   obj5 = tuna_can
;   obj6 = wood_L_shape
;   obj7 = wood_short_midPoint
(define (problem woodworking-screw-slot)
  (:domain woodworking)
  (:objects
    screw1 - screw
    wood-block - block
    obj0 obj1 obj2 obj3 obj4 obj5 obj6 obj7 - cons-part)
  (:init
    (proud screw1 wood-block))
  (:goal (turned screw1 wood-block)))
