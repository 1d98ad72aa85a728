"""Perceived objects -> the estimates the skills aim at (the executive converts between them).

Perception sees an object as the points of its cluster (:class:`~perception.scene_object.
SceneObject`); a skill needs the pose of the object's model, because its grasp points and join
features are given in the model's frame. :class:`Estimator` registers the named object's model
(its catalogue spec's parts, or a foreign object's visual mesh) to the cluster's points
(:func:`perception.registration.fit_model`) and hands the skills a
:class:`~manipulation.skills.estimate.ObjectEstimate`. Fits are remembered per view: a skill
after a look the object did not change in reuses it. The turn a fit ends on is the prior of the
next, which breaks the ties of objects that look alike both ways round; the first prior is the
turn the robot was told.

The camera sees a flat part from above: its top face fixes the height only as well as the
points' noise and the model's thickness agree, and fits of parts a few millimetres thick came
out 5-8 mm too high (``benchmarks/aim_cost.py``), so the jaws pushed them away. An object whose
fit lies within :data:`REST_TOLERANCE_M` of resting on the table the segmentation found is set
down on it (:func:`rest_on`); one further off (on another object) keeps its fitted height.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping

import numpy as np
from numpy.typing import NDArray

from toolsmith.manipulation.skills.estimate import ObjectEstimate
from toolsmith.perception.lost_objects import KnownModels
from toolsmith.perception.point_cloud import TablePlane
from toolsmith.perception.registration import ModelFit, fit_model, object_model
from toolsmith.perception.scene_object import SceneObject
from toolsmith.worlds.object_spec import ObjectSpec

logger = logging.getLogger(__name__)

MIN_INLIER_SHARE = 0.5
"""A fit is acted on only when at least this share of the cluster's points lie on the model.

Set from the pose benchmark before any sweep (``benchmarks/results/pose_estimates_paper-sim.json``):
the 16 of its 555 fits below 0.5 are all more than 1 cm off (merged or split clusters); none
of the others is rejected. A fit with a good share can still be the wrong way round (an
elongated object fitted end for end), which this does not catch.
"""

REST_TOLERANCE_M = 0.015
"""A fit whose model's lowest point is within this of the table plane is set down on the plane.

Set before any sweep from the on-table trial of ``benchmarks/aim_cost.py`` at ecda1ac (flat
parts fitted 5-8 mm high; its results file was retired when the executive took the fix up). An
object on another object lies further up by the other's thickness, so it keeps its height when
the one under it is thicker than this; one on a thinner part is set down into that part (not
yet told apart: the cloud under the footprint would show it).
"""


def rest_on(
    estimate: ObjectEstimate, model: NDArray[np.float64], support: TablePlane
) -> ObjectEstimate:
    """Return ``estimate`` moved along z so its model's lowest point lies on ``support``.

    Unchanged when that point is more than :data:`REST_TOLERANCE_M` from the plane (the
    object is not lying on the table, or the fit is wrong in some other way). The residual
    ``rms_m`` is the fit's, not recomputed at the new height.

    Args:
        estimate: The fitted estimate.
        model: (M, 3) float64 its model's surface points, object frame, m.
        support: The table plane the segmentation found.

    Returns:
        The estimate set down, or ``estimate`` itself.
    """
    world = model @ estimate.rotation.T + estimate.position_m
    clearance = float((world @ support.normal).min() + support.offset_m)
    if abs(clearance) > REST_TOLERANCE_M:
        return estimate
    position = estimate.position_m - np.array([0.0, 0.0, clearance / support.normal[2]])
    return ObjectEstimate(position, estimate.rotation, estimate.points_world, estimate.rms_m)


class Estimator:
    """Registers the named objects' models to what the camera saw of them.

    Args:
        specs: Object name -> its model (catalogue spec; a foreign object's visual mesh).
        told_yaws: Object name -> the turn the robot was told (rad): the first prior.
    """

    def __init__(self, specs: Mapping[str, ObjectSpec], told_yaws: Mapping[str, float]) -> None:
        self._specs = specs
        self._yaws = dict(told_yaws)
        self._models: dict[str, NDArray[np.float64]] = {}
        self._fits: dict[str, tuple[NDArray[np.float64], ModelFit]] = {}

    def estimate(self, obj: SceneObject, support: TablePlane | None = None) -> ObjectEstimate:
        """Return the estimate of ``obj`` (fitted once per view of it).

        Args:
            obj: The object as perceived.
            support: The table plane the segmentation found, if any: a fit near resting on it
                is set down on it (:func:`rest_on`).

        Raises:
            KeyError: ``obj`` names no object with a model.
        """
        fit = self.fit(obj)
        estimate = ObjectEstimate(fit.position_m, fit.rotation, obj.points_world, fit.rms_m)
        if support is None:
            return estimate
        return rest_on(estimate, self._models[obj.name], support)

    def known(self, names: Iterable[str]) -> KnownModels:
        """Return the models of ``names`` and the turns they were last fitted at (or told).

        Args:
            names: Object names; those without a spec are left out.

        Returns:
            Their models (object frame) and turns, for the split of a lost object by models.
        """
        points = {name: self.model(name) for name in names if name in self._specs}
        return KnownModels(points, {n: y for n, y in self._yaws.items() if n in points})

    def model(self, name: str) -> NDArray[np.float64]:
        """Return (M, 3) float64 the model points of object ``name``, object frame, m.

        Raises:
            KeyError: ``name`` has no spec.
        """
        model = self._models.get(name)
        if model is None:
            model = self._models[name] = object_model(self._specs[name])
        return model

    def why_not(self, obj: SceneObject) -> str | None:
        """Return why ``obj``'s fit is too poor to act on, or None when it is good enough."""
        fit = self.fit(obj)
        if fit.inlier_share < MIN_INLIER_SHARE:
            return (f"its model fits {100 * fit.inlier_share:.0f} % of the points seen, "
                    f"under {100 * MIN_INLIER_SHARE:.0f} %")  # fmt: skip
        return None

    def fit(self, obj: SceneObject) -> ModelFit:
        """Return the model fit of ``obj``'s current points (remembered for the same points).

        A fit good enough to act on gives its turn to the next fit as its prior; a poor one
        leaves the prior as it was.
        """
        held = self._fits.get(obj.name)
        if held is not None and held[0] is obj.points_world:
            return held[1]
        fit = fit_model(obj.points_world, self.model(obj.name), self._yaws.get(obj.name))
        logger.debug("%s fitted: rms %.1f mm, %.0f %% of its points on the model", obj.name,
                     1000 * fit.rms_m, 100 * fit.inlier_share)  # fmt: skip
        if fit.inlier_share >= MIN_INLIER_SHARE:
            self._yaws[obj.name] = fit.yaw_rad
        self._fits[obj.name] = (obj.points_world, fit)
        return fit
