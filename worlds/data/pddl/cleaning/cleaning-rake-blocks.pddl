; cleaning-rake-blocks: Rake at least three of the scattered blocks into the marked zone, with a rake built from two of the objects.
; The parts stand for the objects of worlds/data/scenarios/cleaning-rake-blocks.json, in order:
;   obj0 = foam_roll
;   obj1 = hotdog
;   obj2 = plastic_claw
;   obj3 = plastic_handle
;   obj4 = popcorn
;   obj5 = purple_foam
;   obj6 = tongs
;   obj7 = wood_comb
(define (problem cleaning-rake-blocks)
  (:domain cleaning)
  (:objects
    blocks - items
    target-zone - zone
    obj0 obj1 obj2 obj3 obj4 obj5 obj6 obj7 - cons-part)
  (:init
    (scattered blocks))
  (:goal (gathered blocks target-zone)))
