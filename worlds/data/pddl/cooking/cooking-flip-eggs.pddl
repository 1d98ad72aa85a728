; cooking-flip-eggs: Fry an egg: flip the egg (a pancake-like disc) over in the pan and leave it there, with a spatula built from two of the objects.
; The parts stand for the objects of worlds/data/scenarios/cooking-flip-eggs.json, in order:
;   obj0 = beans_tin
;   obj1 = blue_cup
;   obj2 = coin
;   obj3 = donut
;   obj4 = foam_plate
;   obj5 = metal_square
;   obj6 = popcorn
;   obj7 = tongs
;   obj8 = wood_comb
;   obj9 = yellow_foam
(define (problem cooking-flip-eggs)
  (:domain cooking)
  (:objects
    egg - food
    frying-pan - pan
    obj0 obj1 obj2 obj3 obj4 obj5 obj6 obj7 obj8 obj9 - cons-part)
  (:init
    (in egg frying-pan))
  (:goal (and (flipped egg) (in egg frying-pan))))
