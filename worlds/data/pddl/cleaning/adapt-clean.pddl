; adapt-clean: tidy up by raking the blocks into the zone (a rake) or wiping the pane (a
; squeegee), whichever tool the objects allow. A template: the executive declares one part
; obj<i> per scenario object.
(define (problem adapt-clean)
  (:domain cleaning)
  (:objects
    blocks - items
    target-zone - zone
    window - pane
    obj0 obj1 - cons-part)
  (:init
    (scattered blocks)
    (dirty window))
  (:goal (tidied)))
