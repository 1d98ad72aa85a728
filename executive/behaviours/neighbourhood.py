"""The use's neighbourhood: what lies on or against a prop that the tool is to work on.

A use measured short may say nothing about the construction when the neighbourhood was
disturbed: a part an earlier attempt left lying on the nail, a stray object in the pan. The
robot is told where each prop stands (the task names them, as it names the objects); how far
it reaches is seen: :func:`prop_areas` takes, from the first camera frame, the points of the
clusters bound to no name whose centres lie within :data:`PROP_SEARCH_M` of the told place.
After every attempt :func:`intruders` names the perceived objects (never the construction's
parts) with points inside an area; the repair reports them (trace ``neighbourhood``) and, when a
use fell short with one there, counts the failure as an execution failure: the object is moved
away and the plan starts again (:class:`~executive.behaviours.repair.Repair`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from toolsmith.perception.scene_object import SceneObject
    from toolsmith.perception.segmentation import ObjectCluster

PROP_SEARCH_M = 0.15
"""An unnamed cluster belongs to a prop when its centre lies this close to the prop's told
place (m, horizontally)."""

AREA_MARGIN_M = 0.02
"""A prop's area reaches this much (m) beyond its farthest seen point."""

MIN_AREA_M = 0.05
"""The smallest area a prop gets (m): a prop the camera hardly sees still has one."""

INTRUDER_POINTS = 10
"""An object is in a prop's area with at least this many of its points there."""


@dataclass(frozen=True)
class PropArea:
    """Where a prop stands and how far it reaches.

    Attributes:
        kind: The prop's kind (``nail``, ``pan``, ...).
        xy_m: Its told place (x, y), world frame, m.
        radius_m: How far from there it reaches, as seen (m, horizontally).
        already: Objects in the area in the first frame (where the scene put them): never
            reported.
    """

    kind: str
    xy_m: tuple[float, float]
    radius_m: float
    already: tuple[str, ...] = ()


def prop_areas(
    props: Sequence[tuple[str, float, float]],
    unnamed: Sequence[ObjectCluster],
    scene: Mapping[str, SceneObject],
) -> tuple[PropArea, ...]:
    """Return each prop's area from the clusters the first frame bound to no name.

    Args:
        props: The told props: (kind, x, y), m.
        unnamed: The first frame's clusters bound to no declared object.
        scene: The first frame's named objects (those already in an area are never reported).
    """
    areas = []
    for kind, x, y in props:
        place = np.array([x, y])
        mine = [c.points for c in unnamed
                if np.linalg.norm(c.centroid[:2] - place) <= PROP_SEARCH_M]  # fmt: skip
        reach = 0.0
        if mine:
            points = np.concatenate(mine)[:, :2]
            reach = float(np.max(np.linalg.norm(points - place, axis=1)))
        area = PropArea(kind, (x, y), max(MIN_AREA_M, reach) + AREA_MARGIN_M)
        already = tuple(name for name, _ in intruders([area], scene, ()))
        areas.append(PropArea(kind, (x, y), area.radius_m, already))
    return tuple(areas)


def intruders(
    areas: Sequence[PropArea], scene: Mapping[str, SceneObject], keep: Sequence[str]
) -> list[tuple[str, str]]:
    """Return (object, prop kind) for every perceived object lying in a prop's area.

    Args:
        areas: The props' areas.
        scene: The objects as last seen.
        keep: Objects never reported (the construction's parts, in the hand or put back).
    """
    found = []
    for area in areas:
        place = np.asarray(area.xy_m)
        for name, obj in scene.items():
            if name in keep or name in area.already:
                continue
            inside = np.linalg.norm(obj.points_world[:, :2] - place, axis=1) <= area.radius_m
            if int(np.count_nonzero(inside)) >= INTRUDER_POINTS:
                found.append((name, area.kind))
    return found
