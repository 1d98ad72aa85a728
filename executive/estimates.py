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
"""

from __future__ import annotations

import logging
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from toolsmith.manipulation.skills.estimate import ObjectEstimate
from toolsmith.perception.registration import ModelFit, fit_model, object_model
from toolsmith.perception.scene_object import SceneObject
from toolsmith.worlds.object_spec import ObjectSpec

logger = logging.getLogger(__name__)


class Estimator:
    """Registers the named objects' models to what the camera saw of them.

    Args:
        specs: Object name -> its model (catalogue spec; a foreign object's stand-in boxes).
        told_yaws: Object name -> the turn the robot was told (rad): the first prior.
    """

    def __init__(self, specs: Mapping[str, ObjectSpec], told_yaws: Mapping[str, float]) -> None:
        self._specs = specs
        self._yaws = dict(told_yaws)
        self._models: dict[str, NDArray[np.float64]] = {}
        self._fits: dict[str, tuple[NDArray[np.float64], ModelFit]] = {}

    def estimate(self, obj: SceneObject) -> ObjectEstimate:
        """Return the estimate of ``obj`` (fitted once per view of it).

        Raises:
            KeyError: ``obj`` names no object with a model.
        """
        fit = self.fit(obj)
        return ObjectEstimate(fit.position_m, fit.rotation, obj.points_world, fit.rms_m)

    def fit(self, obj: SceneObject) -> ModelFit:
        """Return the model fit of ``obj``'s current points (remembered for the same points)."""
        held = self._fits.get(obj.name)
        if held is not None and held[0] is obj.points_world:
            return held[1]
        model = self._models.get(obj.name)
        if model is None:
            model = self._models[obj.name] = object_model(self._specs[obj.name])
        fit = fit_model(obj.points_world, model, self._yaws.get(obj.name))
        logger.debug("%s fitted: rms %.1f mm, %.0f %% of its points on the model", obj.name,
                     1000 * fit.rms_m, 100 * fit.inlier_share)  # fmt: skip
        self._yaws[obj.name] = fit.yaw_rad
        self._fits[obj.name] = (obj.points_world, fit)
        return fit
