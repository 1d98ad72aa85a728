"""The task props' moving parts read from a camera frame: the nail head, the screw slot, the egg.

The robot is told each prop's kind, fixed place and dimensions
(:class:`~toolsmith.worlds.props.registry.ToldProp`); what moves during the task is read here
from the camera, never from the simulator. The segmentation drops the props' points, so a
reading starts from the frame's raw pixels: every pixel with depth, deprojected to the world
(:func:`~toolsmith.worlds.camera.depth_to_points`), within :data:`NEAR_M` (horizontally) of the
prop's told place, taken into the prop's frame (z up from its told origin).

- nail: the head's top height. The points within the head's told radius and above the block
  top are the head (its top face, the rim of its side, the shaft below it); of those, the ones
  in the :data:`TOP_BAND_M` below the head's highest (its 90th height percentile, so a noise
  spike does not set it) are its top face, and their median height is read.
- screw: the slot's yaw. The points over the head are compared, for each yaw in 1 degree steps
  over half a turn, with the head's top as the told dimensions shape it (two ridge tops beside
  the slot, the head disc around them, each point probed along its camera ray); the best yaw is
  read, and of two distinct yaws that fit alike the one nearer the prior (the told yaw, or the
  last yaw read).
- pan: the egg's centre. The points inside the pan's rim (5 mm in from its wall) seen less
  than :data:`EGG_BAND_M` below the egg's told top height are its top face; each is moved along
  its camera ray onto that plane and weighs as the patch its pixel covers; their weighted
  centroid, re-centred three times on those within the egg's radius, is read (its height less
  half the thickness). An egg lying against the wall loses its outer strip to the rim's margin
  and reads toward the pan's middle (``benchmarks/prop_readings.py``'s ``pan_wall``: 2.9 mm
  median error, 8.9 mm at most, against 2.1 and 2.9 mm within 5 cm of the middle).

A nail's and a screw's target lies on its told axis: of the nail only the head's height is
read, of the screw only the slot's turn (its target's height is told).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from toolsmith.perception.errors import PerceptionError
from toolsmith.worlds.camera import CameraFrame, depth_to_points
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.props import NailParams, PanParams, ScrewParams
from toolsmith.worlds.props.registry import ToldProp

NEAR_M = 0.15
"""Only points within this horizontal distance of a prop's told place are read (m)."""

TOP_BAND_M = 0.005
"""The nail head's top face: the head points this close below its highest (m)."""

YAW_STEP_RAD = math.radians(1.0)
"""The screw's slot yaw is searched in these steps over half a turn."""

RESIDUAL_CLIP_M = 0.003
"""A point's height residual against the slot model counts at most this much (m): a stray
point (the ridge's side, noise) cannot outweigh the many that fit."""

TIE_SHARE = 0.05
"""Two distinct slot yaws fit alike when their scores differ by less than this share of the
score range over all yaws; the one nearer the prior is read."""

DISTINCT_RAD = math.radians(20.0)
"""Slot yaws closer than this are one fit (the neighbours of a best yaw always score alike)."""

EGG_BAND_M = 0.002
"""The egg's top face: the points seen less than this below its told height (m; about the
depth noise's sigma at the camera's distance, so the side face's pixels mostly fall below)."""

MIN_POINTS = {"nail": 8, "screw": 20, "pan": 30}
"""The fewest points of the moving part for a reading."""

READABLE = frozenset(MIN_POINTS)
"""The prop kinds whose moving part is read (the others' targets are their fixed bodies)."""


@dataclass(frozen=True)
class PropReading:
    """What a camera frame showed of a prop's moving part.

    Attributes:
        kind: the prop kind, e.g. ``"nail"``.
        target_m: (3,) float64 world point, m, where a tool should act: the nail head's top
            centre, the screw slot's centre (half-way up the ridges), the egg's centre. None
            when nothing was read.
        slot_yaw_rad: the screw slot's direction in the world, yaw about z in [-pi/2, pi/2)
            (the slot looks the same half a turn round); None for other kinds and when nothing
            was read.
        points: how many points the reading used (those near the told place when it failed).
        why_not: why nothing was read, or None when ``target_m`` holds the reading.
        last_yaw_rad: for a screw read before but not now, the slot yaw read last (the next
            reading's prior); None otherwise.
    """

    kind: str
    target_m: NDArray[np.float64] | None
    slot_yaw_rad: float | None
    points: int
    why_not: str | None = None
    last_yaw_rad: float | None = None

    def __post_init__(self) -> None:
        """Check the reading's consistency; copy the target read-only.

        Raises:
            PerceptionError: a reading without a target and a reason, both, a target not (3,)
                finite, a slot yaw on another kind or out of range, or a negative count.
        """
        if not isinstance(self.kind, str) or not self.kind:
            raise PerceptionError(f"PropReading.kind: expected a prop kind, got {self.kind!r}")
        if (self.target_m is None) == (self.why_not is None):
            raise PerceptionError(
                f"PropReading({self.kind}): expected either a target or a reason, not "
                f"{'both' if self.target_m is not None else 'neither'}"
            )
        if self.target_m is not None:
            target = np.array(self.target_m, dtype=np.float64)
            if target.shape != (3,) or not np.all(np.isfinite(target)):
                raise PerceptionError(
                    f"PropReading({self.kind}).target_m: expected 3 finite numbers, got {target}"
                )
            target.setflags(write=False)
            object.__setattr__(self, "target_m", target)
        self._check_yaw()
        if self.last_yaw_rad is not None and (
            self.target_m is not None or not math.isfinite(self.last_yaw_rad)
        ):
            raise PerceptionError(
                f"PropReading({self.kind}).last_yaw_rad: only an unread reading carries a "
                f"finite last yaw, got {self.last_yaw_rad}"
            )
        if isinstance(self.points, bool) or not isinstance(self.points, int) or self.points < 0:
            raise PerceptionError(
                f"PropReading({self.kind}).points: expected a count, got {self.points!r}"
            )

    def _check_yaw(self) -> None:
        """Raise PerceptionError unless the slot yaw fits the kind and the range."""
        yaw = self.slot_yaw_rad
        if yaw is None:
            if self.kind == "screw" and self.target_m is not None:
                raise PerceptionError("PropReading(screw): a reading needs a slot yaw")
            return
        if self.kind != "screw" or self.target_m is None:
            raise PerceptionError(f"PropReading({self.kind}): only a screw reading has a slot yaw")
        if not (math.isfinite(yaw) and -math.pi / 2 <= yaw < math.pi / 2):
            raise PerceptionError(
                f"PropReading(screw).slot_yaw_rad: expected a yaw in [-pi/2, pi/2), got {yaw}"
            )

    @classmethod
    def unread(cls, kind: str, points: int, why: str) -> PropReading:
        """Return the reading of a prop the frame did not show well enough, and why."""
        return cls(kind, None, None, points, why)


def read_props(
    frame: CameraFrame,
    told: Sequence[ToldProp],
    previous: Mapping[str, PropReading] | None = None,
) -> dict[str, PropReading]:
    """Read every readable prop's moving part from one frame.

    Args:
        frame: the camera frame.
        told: the props as the robot is told them (kinds outside :data:`READABLE` are skipped:
            their targets are their fixed bodies).
        previous: the last readings by kind; a screw's last slot yaw is its prior (an unread
            reading carries the yaw read before it, so one occluded frame keeps the prior).

    Returns:
        Prop kind -> reading (the first prop of a kind; the skills act on that one); empty,
        and the frame left unread, when no told prop is readable.
    """
    readable = [prop for prop in told if prop.kind in READABLE]
    readings: dict[str, PropReading] = {}
    if not readable:
        return readings
    view = _View.of(frame)
    for prop in readable:
        if prop.kind in readings:
            continue
        prior = _prior_yaw((previous or {}).get(prop.kind))
        reading = _read(view, prop, prior)
        if reading.target_m is None and prior is not None:
            reading = dataclasses.replace(reading, last_yaw_rad=prior)
        readings[prop.kind] = reading
    return readings


def _prior_yaw(last: PropReading | None) -> float | None:
    """The slot yaw a reading after ``last`` starts from: the one read last, if any."""
    if last is None:
        return None
    return last.slot_yaw_rad if last.slot_yaw_rad is not None else last.last_yaw_rad


def read_prop(
    frame: CameraFrame, told: ToldProp, prior_yaw_rad: float | None = None
) -> PropReading:
    """Read one prop's moving part from a camera frame.

    Args:
        frame: the camera frame.
        told: the prop as the robot is told it.
        prior_yaw_rad: a screw's prior slot yaw (world, rad; the last reading); default the
            told yaw (the slot lies along the prop's x axis at the start).

    Returns:
        The reading, or an unread one saying why.

    Raises:
        PerceptionError: a kind outside :data:`READABLE`.
    """
    _check_readable(told)
    return _read(_View.of(frame), told, prior_yaw_rad)


@dataclass(frozen=True)
class _View:
    """A frame's deprojected pixels and where they were seen from.

    Attributes:
        points: (N, 3) float64 every pixel with depth, world frame, m.
        eye: (3,) float64 the camera's centre, world frame, m.
        axis: (3,) float64 the camera's optical axis (unit), world frame.
    """

    points: NDArray[np.float64]
    eye: NDArray[np.float64]
    axis: NDArray[np.float64]

    @classmethod
    def of(cls, frame: CameraFrame) -> _View:
        """Deproject ``frame``."""
        pose = frame.T_world_camera
        return cls(depth_to_points(frame), pose[:3, 3].copy(), pose[:3, 2].copy())


def _check_readable(told: ToldProp) -> None:
    """Raise PerceptionError unless ``told``'s kind has a moving part to read."""
    if told.kind not in READABLE:
        raise PerceptionError(
            f"read_prop: a {told.kind} prop has no moving part to read "
            f"(readable: {', '.join(sorted(READABLE))})"
        )


def _read(view: _View, told: ToldProp, prior_yaw_rad: float | None) -> PropReading:
    """Read one prop from a deprojected frame (see :func:`read_prop`)."""
    _check_readable(told)
    local = _near_local(view.points, told.pose)
    eye, ahead = _to_local(np.stack([view.eye, view.eye + view.axis]), told.pose)
    if len(local) == 0:
        return PropReading.unread(
            told.kind, 0, f"no camera point within {NEAR_M * 100:g} cm of the {told.kind}'s place"
        )
    if isinstance(told.params, NailParams):
        return _read_nail(local, told.pose, told.params)
    if isinstance(told.params, ScrewParams):
        yaw = prior_yaw_rad if prior_yaw_rad is not None else yaw_of(told.pose)
        return _read_screw(local, eye, told.pose, told.params, yaw)
    assert isinstance(told.params, PanParams)
    return _read_pan(local, eye, ahead - eye, told.pose, told.params)


def yaw_of(pose: Pose) -> float:
    """Return an upright pose's turn about the world z axis, rad in (-pi, pi]."""
    x, y, z, w = pose.quaternion
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _near_local(points: NDArray[np.float64], pose: Pose) -> NDArray[np.float64]:
    """Return the (M, 3) points within :data:`NEAR_M` of the pose, in its frame (m)."""
    origin = np.asarray(pose.position, dtype=np.float64)
    near = points[np.hypot(points[:, 0] - origin[0], points[:, 1] - origin[1]) <= NEAR_M]
    return _to_local(near, pose)


def _to_local(points: NDArray[np.float64], pose: Pose) -> NDArray[np.float64]:
    """Return (N, 3) world points in an upright pose's frame (m)."""
    offset = points - np.asarray(pose.position, dtype=np.float64)
    yaw = yaw_of(pose)
    c, s = math.cos(yaw), math.sin(yaw)
    x = c * offset[:, 0] + s * offset[:, 1]
    y = -s * offset[:, 0] + c * offset[:, 1]
    return np.column_stack([x, y, offset[:, 2]])


def _world(pose: Pose, local: tuple[float, float, float]) -> NDArray[np.float64]:
    """Return a point of the pose's frame in the world, (3,) m."""
    yaw = yaw_of(pose)
    c, s = math.cos(yaw), math.sin(yaw)
    x, y, z = local
    origin = np.asarray(pose.position, dtype=np.float64)
    return origin + np.array([c * x - s * y, s * x + c * y, z])


def _too_few(kind: str, what: str, count: int) -> PropReading:
    """The unread reading of a part with fewer than :data:`MIN_POINTS` points."""
    return PropReading.unread(
        kind, count, f"only {count} camera points on the {what} (needs {MIN_POINTS[kind]})"
    )


def _read_nail(local: NDArray[np.float64], pose: Pose, prm: NailParams) -> PropReading:
    """Read the nail head's top centre from the points near it (prop frame, m)."""
    radius = np.hypot(local[:, 0], local[:, 1])
    above = prm.block_height_m + prm.head_thickness_m / 2
    highest = prm.block_height_m + prm.protrusion_m + prm.head_thickness_m + 0.01
    head = local[(radius <= prm.head_radius_m) & (local[:, 2] > above) & (local[:, 2] < highest)]
    if len(head) < MIN_POINTS["nail"]:
        return _too_few("nail", "nail head", len(head))
    top = float(np.percentile(head[:, 2], 90.0))
    band = head[head[:, 2] >= top - TOP_BAND_M]
    z = float(np.median(band[:, 2]))
    return PropReading("nail", _world(pose, (0.0, 0.0, z)), None, len(band))


def _read_screw(
    local: NDArray[np.float64],
    eye: NDArray[np.float64],
    pose: Pose,
    prm: ScrewParams,
    prior_yaw: float,
) -> PropReading:
    """Read the screw slot's yaw from the points over its head (prop frame, m; ``eye`` too)."""
    head_top = prm.block_height_m + prm.head_thickness_m
    radius = np.hypot(local[:, 0], local[:, 1])
    low, high = head_top - prm.head_thickness_m / 2, head_top + prm.ridge_height_m + 0.005
    over = local[(radius <= prm.head_radius_m) & (local[:, 2] > low) & (local[:, 2] < high)]
    if len(over) < MIN_POINTS["screw"]:
        return _too_few("screw", "screw head", len(over))
    rays = _ray_samples(over, eye)
    yaws = np.arange(0.0, math.pi, YAW_STEP_RAD)
    raw = np.array([_slot_misfit(rays, prm, float(yaw)) for yaw in yaws])
    scores = _smoothed(raw)
    local_yaw = _choose_yaw(yaws, scores, _half_turn(prior_yaw - yaw_of(pose)))
    slot = _half_turn(local_yaw + yaw_of(pose))
    target = _world(pose, (0.0, 0.0, head_top + prm.ridge_height_m / 2))
    return PropReading("screw", target, slot, len(over))


RAY_OFFSETS_M = np.arange(-0.008, 0.0081, 0.0005)
"""Where along its camera ray (m, negative toward the camera) the slot model is probed about
each point: the surface the ray meets first is where the point should be."""


def _ray_samples(points: NDArray[np.float64], eye: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return (N, S, 3) probes along each point's camera ray at :data:`RAY_OFFSETS_M` (m)."""
    direction = points - eye
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return points[:, None, :] + RAY_OFFSETS_M[None, :, None] * direction[:, None, :]


def _slot_misfit(rays: NDArray[np.float64], prm: ScrewParams, yaw: float) -> float:
    """Return how badly the points fit the screw head with its slot along ``yaw`` (m^2).

    The head is its disc and two ridges beside the slot (prop frame, told dimensions). Each
    point's residual is how far along its camera ray (``rays``, :func:`_ray_samples`) the ray
    first enters the head, clipped at :data:`RESIDUAL_CLIP_M`; the mean squared residual is
    returned. Along the ray, not in height: a ridge hides the slot floor and the disc behind
    it from the slanted camera, and its side faces are seen.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    along = c * rays[..., 0] + s * rays[..., 1]
    across = np.abs(-s * rays[..., 0] + c * rays[..., 1])
    head_top = prm.block_height_m + prm.head_thickness_m
    disc = (np.hypot(rays[..., 0], rays[..., 1]) <= prm.head_radius_m) & (rays[..., 2] <= head_top)
    ridge = (np.abs(along) <= 0.9 * prm.head_radius_m) & (across >= prm.slot_width_m / 2)
    ridge &= (across <= prm.slot_width_m / 2 + prm.ridge_width_m) & (
        rays[..., 2] <= head_top + prm.ridge_height_m
    )
    inside = disc | ridge | (rays[..., 2] <= prm.block_height_m)
    first = np.argmax(inside, axis=1)
    residual = np.where(inside.any(axis=1), np.abs(RAY_OFFSETS_M[first]), RESIDUAL_CLIP_M)
    return float(np.mean(np.minimum(residual, RESIDUAL_CLIP_M) ** 2))


SMOOTHING_STEPS = 3
"""The misfit is averaged over this many yaw steps either side (circularly over the half
turn) before its minimum is taken: the fit's floor is flat and noisy over a few degrees."""


def _smoothed(scores: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return (K,) ``scores`` averaged over :data:`SMOOTHING_STEPS` neighbours, circularly."""
    shifts = range(-SMOOTHING_STEPS, SMOOTHING_STEPS + 1)
    return np.asarray(np.mean([np.roll(scores, k) for k in shifts], axis=0), dtype=np.float64)


def _choose_yaw(yaws: NDArray[np.float64], scores: NDArray[np.float64], prior: float) -> float:
    """Return the best-fitting yaw, or of distinct yaws that fit alike the one nearest ``prior``.

    Args:
        yaws: (K,) float64 candidate yaws over half a turn, rad.
        scores: (K,) float64 their misfits (lower is better).
        prior: the prior yaw, rad (compared modulo half a turn).
    """
    tie = scores.min() + TIE_SHARE * (scores.max() - scores.min())
    order = np.argsort(scores)
    minima: list[float] = []
    for index in order:
        if scores[index] > tie:
            break
        yaw = float(yaws[index])
        if all(abs(_half_turn(yaw - other)) >= DISTINCT_RAD for other in minima):
            minima.append(yaw)
    return min(minima, key=lambda yaw: abs(_half_turn(yaw - prior)))


def _half_turn(angle: float) -> float:
    """Return ``angle`` (rad) wrapped into [-pi/2, pi/2): a direction without a sense.

    The modulo can round a hair below -pi/2 up to +pi/2; that end is turned back.
    """
    wrapped = (angle + math.pi / 2) % math.pi - math.pi / 2
    return wrapped - math.pi if wrapped >= math.pi / 2 else wrapped


def _read_pan(
    local: NDArray[np.float64],
    eye: NDArray[np.float64],
    axis: NDArray[np.float64],
    pose: Pose,
    prm: PanParams,
) -> PropReading:
    """Read the egg's centre from the points of its top face (prop frame, m).

    The top face lies flat at the told height (the floor plus the egg's thickness). Its points
    are those seen less than :data:`EGG_BAND_M` below it; each is moved along its camera ray
    onto that plane (the depth noise then shifts none sideways) and weighs as the patch of the
    plane its pixel covers (the cube of its depth along the camera ``axis``), so the nearer
    half of the face, seen by more pixels, does not pull the centre toward the camera.
    """
    top_z = prm.base_thickness_m + prm.pancake_thickness_m
    radius = np.hypot(local[:, 0], local[:, 1])
    inside = radius <= prm.pan_radius_m - prm.wall_thickness_m - 0.005
    band = (local[:, 2] > top_z - EGG_BAND_M) & (local[:, 2] < top_z + 0.008)
    seen = local[inside & band]
    if len(seen) < MIN_POINTS["pan"]:
        return _too_few("pan", "egg", len(seen))
    ray = seen - eye
    on_plane = eye + ray * ((top_z - eye[2]) / ray[:, 2])[:, None]
    weight = ((on_plane - eye) @ axis) ** 3
    centre = np.median(on_plane[:, :2], axis=0)
    for _ in range(3):
        face = np.linalg.norm(on_plane[:, :2] - centre, axis=1) <= prm.pancake_radius_m
        if np.count_nonzero(face) < MIN_POINTS["pan"]:
            return _too_few("pan", "egg", int(np.count_nonzero(face)))
        centre = (on_plane[face, :2] * weight[face, None]).sum(axis=0) / weight[face].sum()
    z = top_z - prm.pancake_thickness_m / 2
    target = _world(pose, (float(centre[0]), float(centre[1]), z))
    return PropReading("pan", target, None, int(np.count_nonzero(face)))
