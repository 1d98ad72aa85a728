; adapt-cook: ready the meal by flipping the egg (a spatula) or scooping the beans (a ladle),
; whichever tool the objects allow. A template: the executive declares one part obj<i> per
; scenario object.
(define (problem adapt-cook)
  (:domain cooking)
  (:objects
    egg beans - food
    frying-pan - pan
    stock-pot - pot
    soup-bowl - bowl
    obj0 obj1 - cons-part)
  (:init
    (in egg frying-pan)
    (in beans stock-pot))
  (:goal (meal-ready)))
