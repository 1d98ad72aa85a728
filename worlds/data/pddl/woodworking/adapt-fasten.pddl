; adapt-fasten: fasten the block with the nail (a hammer) or the screw (a screwdriver), whichever
; tool the objects allow. A template: the executive declares one part obj<i> per scenario object.
(define (problem adapt-fasten)
  (:domain woodworking)
  (:objects
    nail1 - nail
    screw1 - screw
    wood-block - block
    obj0 obj1 - cons-part)
  (:init
    (proud nail1 wood-block)
    (proud screw1 wood-block))
  (:goal (fastened wood-block)))
