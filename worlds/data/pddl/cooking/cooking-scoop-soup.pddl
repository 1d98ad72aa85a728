; cooking-scoop-soup: Serve the soup: carry at least three beans from the pot to the bowl, with a ladle built from two of the objects.
; The parts stand for the objects of worlds/data/scenarios/cooking-scoop-soup.json, in order:
;   obj0 = blue_cup
;   obj1 = coin
;   obj2 = foam_plate
;   obj3 = fork
;   obj4 = red_bowl
;   obj5 = square_cardboard
;   obj6 = steel_bowl_small
;   obj7 = wood_long_endPoint
(define (problem cooking-scoop-soup)
  (:domain cooking)
  (:objects
    beans - food
    stock-pot - pot
    soup-bowl - bowl
    obj0 obj1 obj2 obj3 obj4 obj5 obj6 obj7 - cons-part)
  (:init
    (in beans stock-pot))
  (:goal (in beans soup-bowl)))
