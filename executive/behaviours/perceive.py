"""The Perceive phase: camera frame -> named objects, then a spectrometer scan of each.

:class:`PerceiveScene` captures one frame in a tick and segments it in the next (clusters bound
to the declared names); the same frame gives the props' moving parts (the nail head, the screw
slot, the egg: :func:`~toolsmith.perception.prop_readings.read_props`), as every later look does.
:class:`ScanObjects` moves the spectrometer over each perceived object
in turn (a :class:`~manipulation.skills.ScanSkill`, stepped a bounded number of physics steps a
tick); when the ray misses (a cup's opening, a bowl's inside), it tries once more over the
object's highest perceived point, where the rim or the top is.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from toolsmith.executive import blackboard_keys as keys
from toolsmith.executive.behaviours.base import ExecutiveBehaviour, Status
from toolsmith.executive.behaviours.neighbourhood import PROP_SEARCH_M, prop_areas
from toolsmith.executive.behaviours.records import RunOutcome
from toolsmith.executive.behaviours.stepping import SkillRunner

if TYPE_CHECKING:
    from toolsmith.executive.behaviours.base import Services
    from toolsmith.perception.prop_readings import PropReading
    from toolsmith.perception.scene_object import SceneObject
    from toolsmith.perception.segmentation import DeclaredObject, SceneSegmentation
    from toolsmith.worlds.camera import CameraFrame
    from toolsmith.worlds.spectrometer import SpectrumReading


class PerceiveScene(ExecutiveBehaviour):
    """Capture a camera frame and bind its clusters to the declared objects."""

    phase = "perceive"
    writes = (keys.SCENE, keys.SUPPORT, keys.OUTCOME, keys.PROP_AREAS, keys.PROP_READINGS)

    def __init__(self, name: str = "Perceive scene") -> None:
        super().__init__(name)
        self._frame: CameraFrame | None = None

    def initialise(self) -> None:
        """Forget any earlier frame."""
        self._frame = None

    def poll(self) -> Status:
        """Capture in the first tick, segment in the second."""
        services = self.services
        if self._frame is None:
            self._frame = services.robot.capture()
            return Status.RUNNING
        from toolsmith.perception.errors import PerceptionError

        try:
            segmentation = services.segmenter(self._frame, services.declared)
        except PerceptionError as exc:
            self.feedback_message = f"perception failed: {exc}"
            self.bb.set(keys.OUTCOME, RunOutcome("perception_failed", self.feedback_message))
            return Status.FAILURE
        objects = segmentation.scene_objects()
        scene = MappingProxyType({o.name: o for o in objects})
        self.bb.set(keys.SCENE, scene)
        areas = prop_areas(services.props, segmentation.unmatched_clusters, scene)
        self.bb.set(keys.PROP_AREAS, areas)
        self.bb.set(keys.SUPPORT, segmentation.cloud.plane if segmentation.cloud else None)
        readings = read_prop_parts(services, self._frame)
        self.bb.set(keys.PROP_READINGS, readings)
        services.trace.emit(
            "perception",
            stage="segmentation",
            objects={o.name: _summary(o) for o in objects},
            unmatched_objects=list(segmentation.unmatched_objects),
            unnamed_clusters=len(segmentation.unmatched_clusters),
            prop_areas={a.kind: round(a.radius_m, 4) for a in areas},
            prop_readings={k: reading_summary(r) for k, r in readings.items()},
        )
        self.feedback_message = f"{len(objects)} of {len(services.declared)} objects found"
        return Status.SUCCESS


def read_prop_parts(
    services: Services,
    frame: CameraFrame,
    before: Mapping[str, PropReading] | None = None,
) -> Mapping[str, PropReading]:
    """Return the told props' moving parts as ``frame`` shows them (kind -> reading).

    Args:
        services: The run's services (the told props).
        frame: The camera frame.
        before: The last readings (a screw's last slot yaw is its prior), or None.

    Returns:
        Prop kind -> reading, read-only (kinds whose target is a fixed body are not read).
    """
    from toolsmith.perception.prop_readings import read_props

    return MappingProxyType(read_props(frame, services.told_props, before))


def reading_summary(reading: PropReading) -> dict[str, object]:
    """Return the trace's view of one prop reading (rounded target, yaw, points, why not)."""
    target = None if reading.target_m is None else [round(float(v), 4) for v in reading.target_m]
    yaw = None if reading.slot_yaw_rad is None else round(reading.slot_yaw_rad, 4)
    return {"target_m": target, "slot_yaw_rad": yaw, "points": reading.points,
            "why_not": reading.why_not}  # fmt: skip


class Sight(NamedTuple):
    """What a look at the table found.

    Attributes:
        scene: The named objects as perceived (those the frame did not show as last seen).
        occupied: (N, 3) float64 every point seen above the table (objects, props), m.
        props: The props' moving parts as the frame showed them (kind -> reading).
    """

    scene: Mapping[str, SceneObject]
    occupied: NDArray[np.float64]
    props: Mapping[str, PropReading] = MappingProxyType({})


def look_again(
    services: Services,
    frame: CameraFrame,
    scene: Mapping[str, SceneObject],
    moved: Mapping[str, tuple[float, float]] | None = None,
    props_before: Mapping[str, PropReading] | None = None,
) -> Sight:
    """Return the scene as a new frame shows it, each object bound to where it was last seen.

    The clusters are bound by the last perceived positions and sizes
    (:func:`~toolsmith.perception.segmentation.seen_again`), not the declared ones; an object
    keeps what was learnt of it (its spectrum, material, features) with its new points, and an
    object the frame does not show keeps its last view, marked not in view (the skills then
    do not aim at it). An object the binding left unbound is looked for once more
    (:func:`~toolsmith.perception.lost_objects.find_lost`): split off a neighbour's cluster it
    was pushed against (by the two objects' models, ``Robot.known_models``, else by the
    neighbour's last view), or in a leftover cluster of its size farther away (never within
    :data:`PROP_SEARCH_M` of a told prop). The trace gets a ``perception`` event of stage
    ``again`` with how far each object moved and which were found again, and how. The props'
    moving parts are read from the same frame (:func:`read_prop_parts`).

    Args:
        services: The run's services (segmenter, declared objects, trace).
        frame: The new camera frame.
        scene: The objects as last perceived.
        moved: Objects the robot has just moved, and where to (x, y, m): their prior is that
            place (with the size last seen), not where they were seen.
        props_before: The props' last readings (priors of the new ones), or None.
    """
    from toolsmith.perception.errors import PerceptionError
    from toolsmith.perception.lost_objects import find_lost

    props = read_prop_parts(services, frame, props_before)
    try:
        segmentation = services.segmenter(frame, _priors(services, scene, moved or {}))
    except PerceptionError as exc:
        services.trace.emit("perception", stage="again", error=str(exc))
        unseen = {name: dataclasses.replace(obj, in_view=False) for name, obj in scene.items()}
        every = _points(o.points_world for o in scene.values())
        return Sight(MappingProxyType(unseen), every, props)
    keep_out = [(x, y, PROP_SEARCH_M) for _, x, y in services.props]
    segmentation, refound = find_lost(segmentation, scene, keep_out, services.robot.known_models())
    updated, shifts = _seen_again(segmentation, scene)
    services.trace.emit("perception", stage="again", moved_m=shifts,
                        unmatched_objects=list(segmentation.unmatched_objects),
                        unnamed_clusters=len(segmentation.unmatched_clusters),
                        refound={r.name: {"how": r.how, "from": r.source,
                                          "moved_m": round(r.moved_m, 4)}
                                 for r in refound},
                        prop_readings={k: reading_summary(r)
                                       for k, r in props.items()})  # fmt: skip
    return Sight(MappingProxyType(updated), _seen(segmentation), props)


def _seen_again(
    segmentation: SceneSegmentation, scene: Mapping[str, SceneObject]
) -> tuple[dict[str, SceneObject], dict[str, float]]:
    """Return the objects with the new frame's points, and how far each bound one moved (m).

    An object keeps what was learnt of it (spectrum, material, features) with its new points;
    one the frame did not bind keeps its last view, marked not in view.
    """
    updated = {name: dataclasses.replace(obj, in_view=False) for name, obj in scene.items()}
    shifts = {}
    for obj in segmentation.scene_objects():
        before = scene.get(obj.name)
        if before is None:
            updated[obj.name] = obj
            continue
        updated[obj.name] = dataclasses.replace(before, points_world=obj.points_world,
                                                pose=obj.pose, in_view=True)  # fmt: skip
        shifts[obj.name] = round(float(np.linalg.norm(obj.centroid - before.centroid)), 4)
    return updated, shifts


def _priors(
    services: Services, scene: Mapping[str, SceneObject], moved: Mapping[str, tuple[float, float]]
) -> tuple[DeclaredObject, ...]:
    """The binding's priors: where each object was last seen (or was just put), and its size."""
    from toolsmith.perception.segmentation import seen_again

    priors = seen_again(list(scene.values()), services.declared)
    return tuple(
        dataclasses.replace(d, position_m=(*moved[d.name], d.position_m[2]))
        if d.name in moved else d
        for d in priors
    )  # fmt: skip


def _seen(segmentation: SceneSegmentation) -> NDArray[np.float64]:
    """Every point a segmentation saw above the table (its cloud, else its clusters), m."""
    if segmentation.cloud is not None:
        return segmentation.cloud.points
    clusters = [*(b.cluster for b in segmentation.bindings.values()),
                *segmentation.unmatched_clusters]  # fmt: skip
    return _points(c.points for c in clusters)


def _points(arrays: Iterable[NDArray[np.float64]]) -> NDArray[np.float64]:
    """The points of some objects or clusters together, (N, 3) m."""
    every = list(arrays)
    return np.concatenate(every) if every else np.zeros((0, 3))


def _summary(obj: SceneObject) -> dict[str, object]:
    """The trace's view of one perceived object."""
    return {
        "points": len(obj.points_world),
        "centroid_m": [round(float(v), 4) for v in obj.centroid],
        "extents_m": [round(float(v), 4) for v in obj.extents_m],
    }


Target = tuple[float, float, float]
"""Where a scan reads: (x, y) on the object's seen surface and z the top of it as seen, m."""


TOP_BAND_M = 0.005
"""Seen points this close below the highest are on a top face (m): a ray down from above one of
them meets the object, where one on a side face, seen from the camera's slant, may miss it."""


FACE_RADIUS_M = 0.006
"""A top-face point deep inside its face has many top-face points within this distance (m)."""


def scan_targets(obj: SceneObject) -> list[Target]:
    """Return where to hold the spectrometer over an object, from its perceived points.

    First over the top-face point (within :data:`TOP_BAND_M` of the highest) that lies deepest
    inside the top face (the most top-face points within :data:`FACE_RADIUS_M`; of those, the
    one nearest the middle of the footprint: a comb or a ring has nothing at the middle
    itself, and an edge's point lets the ray slip past), then over the highest seen point (a
    rim, a top); both at the height of the highest point.
    """
    points = obj.points_world
    low, high = points.min(axis=0), points.max(axis=0)
    middle = (low[:2] + high[:2]) / 2.0
    tops = points[points[:, 2] >= high[2] - TOP_BAND_M][:, :2]
    near = np.linalg.norm(tops[:, None, :] - tops[None, :, :], axis=2) <= FACE_RADIUS_M
    depth = near.sum(axis=1)
    best = np.flatnonzero(depth == depth.max())
    centred = best[int(np.argmin(np.linalg.norm(tops[best] - middle, axis=1)))]
    nearest = tops[centred]
    top = points[int(np.argmax(points[:, 2]))]
    z = round(float(high[2]), 4)
    first = (round(float(nearest[0]), 4), round(float(nearest[1]), 4), z)
    second = (round(float(top[0]), 4), round(float(top[1]), 4), z)
    return [first, second] if second != first else [first]


class ScanObjects(ExecutiveBehaviour):
    """Scan every perceived object with the spectrometer, one skill at a time, then go home.

    The arm ends at its home configuration (the release skill with an empty hand), where every
    construction starts: where the last scan left it, the same join can take another path and
    fail (a suite scene's designated pair, verified from home, did).
    """

    phase = "perceive"
    writes = (keys.SCENE,)

    def __init__(self, name: str = "Scan objects") -> None:
        super().__init__(name)
        self._queue: list[tuple[str, Target]] = []
        self._current: tuple[str, Target] | None = None
        self._runner: SkillRunner | None = None
        self._readings: dict[str, dict[str, object]] = {}
        self._homed = False

    def initialise(self) -> None:
        """Queue the perceived objects, in declaration order."""
        scene: Mapping[str, SceneObject] = self.bb.get(keys.SCENE)
        self._queue = [(name, scan_targets(scene[name])[0]) for name in scene]
        self._current, self._runner, self._readings = None, None, {}
        self._homed = False

    def poll(self) -> Status:
        """Step the current scan; start the next one when it ends."""
        services = self.services
        if self._runner is None:
            if not self._queue and self._homed:
                services.trace.emit("perception", stage="scans", scans=self._readings)
                scanned = sum(1 for r in self._readings.values() if r["scanned"])
                self.feedback_message = f"{scanned} of {len(self._readings)} objects scanned"
                return Status.SUCCESS
            if not self._queue:
                self._current, self._homed = None, True
                self._runner = SkillRunner(services.robot.release(), services)
            else:
                self._current = self._queue.pop(0)
                name, target = self._current
                self._runner = SkillRunner(services.robot.scan(name, target), services)
        result = self._runner.poll()
        if result is None:
            return Status.RUNNING
        if self._current is not None:
            self._record(self._current, result.success, result.reason, result.spectrum,
                         result.measured)  # fmt: skip
        self._runner = None
        return Status.RUNNING

    def _record(
        self,
        current: tuple[str, Target],
        ok: bool,
        reason: str,
        spectrum: SpectrumReading | None,
        measured: Mapping[str, float] | None = None,
    ) -> None:
        """Keep a reading in the scene, or queue the second place to scan from.

        The trace's reading keeps the scan's measurements (``read_other_object`` scores whether
        the aim from the cloud hit another object; the robot never reads it).
        """
        name, target = current
        scene: Mapping[str, SceneObject] = self.bb.get(keys.SCENE)
        targets = scan_targets(scene[name])
        if not ok and target == targets[0] and len(targets) > 1:
            self._queue.insert(0, (name, targets[1]))
            return
        self._readings[name] = {"scanned": ok, "reason": reason, "target_m": list(target),
                                "measured": dict(measured or {})}  # fmt: skip
        if ok:
            updated = dict(scene)
            updated[name] = dataclasses.replace(scene[name], spectrum=spectrum)
            self.bb.set(keys.SCENE, MappingProxyType(updated))

    def terminate(self, new_status: Status) -> None:
        """Stop a scan that is still moving (smoothly)."""
        if self._runner is not None:
            self._runner.stop()
            self._runner = None
