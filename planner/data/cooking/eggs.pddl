; Fried eggs on a plate; ten objects on the table, bound by eggs_set.json in order.
(define (problem fried-eggs)
  (:domain kitchen)
  (:objects
    eggs - food
    fridge counter - place
    bowl pan plate - vessel
    obj0 obj1 obj2 obj3 obj4 obj5 obj6 obj7 obj8 obj9 - part)
  (:init
    (stored eggs fridge)
    (vacant bowl) (vacant pan) (vacant plate)
    (stove pan) (plate plate))
  (:goal (and (cooked eggs) (served eggs plate))))
