"""What a recovery does before a plan starts again: clear what the arm ran into.

An execution failure that names the hand pose its motion found colliding ("arm collides at
(x, y, z) m", "line collides near ...", "no collision-free IK solution for ...") is often an
object in the way: one that earlier attempts left beside the handle, or one that was always
there. From what the camera last saw, :func:`obstruction` finds the perceived object nearest
that point (never the construction's handle), and :func:`free_spot` a free place on the
reachable table for it, as far as possible from every point the camera sees above the table
(objects and props).
A join that could not reach a point near one of its own parts moves that part nearer the arm
instead (:func:`choose_move`). :class:`RecoveryMove` then moves it with the robot's relocate
skill and looks at the table again. Without such a point, an object near it or a free spot, the
recovery only starts the plan again, with the join taking the handle another way
(:class:`~executive.behaviours.repair.Repair`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from toolsmith.executive.behaviours.perceive import Sight, look_again
from toolsmith.executive.behaviours.stepping import SkillRunner

if TYPE_CHECKING:
    from toolsmith.executive.behaviours.base import Services
    from toolsmith.manipulation.skills.results import SkillResult
    from toolsmith.perception.scene_object import SceneObject
    from toolsmith.worlds.camera import CameraFrame

OBSTRUCTION_RADIUS_M = 0.08
"""An object is in the way when some point of it is this close (m, horizontally) to the hand
pose the failed motion named (the planner reports the hand's pose, not where the arm touched)."""

SPOT_CLEARANCE_M = 0.08
"""A free spot keeps at least this far (m, horizontally) from everything the camera sees."""

SPOT_STEP_M = 0.02
"""The grid the free spots are searched on, m."""

SPOT_REACH_M = 0.66
"""A free spot lies within this distance of the robot's base (m), 12 cm inside the workspace
radius (``worlds.layout.WORKSPACE_RADIUS_M``): the arm must put it there and take it again."""

SPOT_MIN_RADIUS_M = 0.45
"""And at least this far from the base (m): the table in front of the base is where the arm's
elbow and wrist pass on every motion. (A first faults-sim sweep with 0.3 m gave up designated
handles after recovery moves with "no collision-free joint path to the goal configuration";
objects set down near the base are the suspected cause, not yet shown.)"""

COMFORT_XY_M = (0.45, 0.0)
"""Where on the table the arm reaches best (m): a part too far to take is moved near here."""

_NUMBER = r"(-?[\d.]+)"
_POINT = re.compile(
    rf"(?:collides (?:at|near)|no collision-free IK solution for|unreachable at) "
    rf"\({_NUMBER}, {_NUMBER}, {_NUMBER}\) m"
)
_COLLIDED = re.compile(r"collides|collision-free")
_OUT_OF_REACH = re.compile(r"unreachable|no collision-free IK|cannot reach")


def collision_point(reason: str) -> NDArray[np.float64] | None:
    """Return where a failed motion collided or could not reach, (3,) world frame m, or None.

    Args:
        reason: The failing skill's reason ("arm collides at (x, y, z) m", "line collides near
            ...", "no collision-free IK solution for ...", "hand pose unreachable at ...").
    """
    match = _POINT.search(reason)
    if match is None:
        return None
    return np.array([float(v) for v in match.groups()], dtype=np.float64)


def obstruction(
    point: NDArray[np.float64], scene: Mapping[str, SceneObject], keep: Sequence[str]
) -> str | None:
    """Return the perceived object nearest ``point`` within :data:`OBSTRUCTION_RADIUS_M`.

    Args:
        point: The hand pose the failed motion named, (3,) m.
        scene: The objects as last perceived.
        keep: Objects never to move (the construction's parts).
    """
    best, best_gap = None, OBSTRUCTION_RADIUS_M
    for name, obj in scene.items():
        if name in keep:
            continue
        gap = float(np.min(np.linalg.norm(obj.points_world[:, :2] - point[:2], axis=1)))
        if gap <= best_gap:
            best, best_gap = name, gap
    return best


def free_spot(
    occupied: NDArray[np.float64],
    avoid: Sequence[NDArray[np.float64]] = (),
    near: tuple[float, float] | None = None,
) -> tuple[float, float] | None:
    """Return a free reachable table spot, or None if none is free.

    A spot is free when it is :data:`SPOT_CLEARANCE_M` from every seen point and every point of
    ``avoid``; of those, the one farthest from everything seen, or with ``near`` the one
    nearest ``near``.

    Args:
        occupied: (N, 3) points the camera sees above the table (objects and props), m.
        avoid: Further points to keep clear of (the failed motion's hand pose).
        near: Prefer the free spot nearest this (x, y), m.
    """
    from toolsmith.worlds.layout import ROBOT_BASE_POSITION_M, table_top_bounds_m

    x_min, x_max, y_min, y_max = table_top_bounds_m()
    margin = SPOT_CLEARANCE_M / 2
    xs = np.arange(x_min + margin, x_max - margin, SPOT_STEP_M)
    ys = np.arange(y_min + margin, y_max - margin, SPOT_STEP_M)
    grid = np.array([(x, y) for x in xs for y in ys], dtype=np.float64)
    base = np.asarray(ROBOT_BASE_POSITION_M[:2])
    radius = np.linalg.norm(grid - base, axis=1)
    grid = grid[(radius <= SPOT_REACH_M) & (radius >= SPOT_MIN_RADIUS_M)]
    seen = [np.asarray(occupied, dtype=np.float64).reshape(-1, 3)[:, :2]]
    seen += [np.asarray(a, dtype=np.float64)[:2].reshape(1, 2) for a in avoid]
    points = np.concatenate(seen)
    if grid.size == 0:
        return None
    gaps = np.full(len(grid), math.inf)
    for chunk in np.array_split(points, max(1, len(points) // 2048 + 1)):
        if len(chunk):
            nearest = np.linalg.norm(grid[:, None, :] - chunk[None, :, :], axis=2).min(axis=1)
            gaps = np.minimum(gaps, nearest)
    free = gaps >= SPOT_CLEARANCE_M
    if not free.any():
        return None
    if near is None:
        best = int(np.argmax(gaps))
    else:
        distance = np.where(free, np.linalg.norm(grid - np.asarray(near), axis=1), np.inf)
        best = int(np.argmin(distance))
    return float(grid[best][0]), float(grid[best][1])


@dataclass(frozen=True)
class Move:
    """The move a recovery chose.

    Attributes:
        name: The object to move, or None (nothing in the way, or no free spot).
        spot: Where to (x, y) m, or None.
        why: In words, for the trace.
    """

    name: str | None
    spot: tuple[float, float] | None
    why: str


def choose_move(reason: str, sight: Sight, keep: Sequence[str], joining: bool = True) -> Move:
    """Return what to move before a failed motion is tried again, from what the camera saw last.

    A collision (or no collision-free pose) near a perceived object other than the
    construction's handle (its action part included: the join goes to wherever it lies): that
    object is in the way and goes to the free spot farthest from everything seen. Otherwise,
    when a join could not reach a point near one of its own parts (no inverse kinematics
    there): that part goes to the free spot nearest :data:`COMFORT_XY_M`. A use's unreachable
    pose is the tool's and the prop's, and moves nothing.

    Args:
        reason: The failing skill's reason.
        sight: The table as last seen.
        keep: The construction's (action part, handle): the handle is never in the way.
        joining: Whether the join failed (else the use).
    """
    point = collision_point(reason)
    if point is None:
        return Move(None, None, "the failure names no point")
    # The action part may be in the way of its own handle: the join goes to wherever it lies.
    name = obstruction(point, sight.scene, keep[1:]) if _COLLIDED.search(reason) else None
    near: tuple[float, float] | None = None
    if name is None and joining and _OUT_OF_REACH.search(reason):
        own = {n: o for n, o in sight.scene.items() if n in keep}
        name = obstruction(point, own, ())
        near = COMFORT_XY_M
    if name is None:
        return Move(None, None, "no perceived object near that point")
    others = [o.points_world for n, o in sight.scene.items() if n != name]
    occupied = np.concatenate([sight.occupied, *others]) if others else sight.occupied
    spot = free_spot(occupied, [point], near)
    role = "is in the way" if near is None else "is out of reach"
    if spot is None:
        return Move(name, None, f"{name} {role}, but no free spot is in reach")
    return Move(name, spot, f"{name} {role}: moved to ({spot[0]:.2f}, {spot[1]:.2f}) m")


class RecoveryMove:
    """Moves an obstruction aside (the relocate skill), then looks again; polled by a behaviour.

    A move that fails is followed by the release skill (the hand may still hold the object).
    Then the table is looked at again with the object expected at its spot; the robot is told
    it lies there (``moved_to``) only when the camera finds it there (:meth:`_look`).

    Args:
        services: The run's services.
        move: What to move (:func:`choose_move`); with no name or spot nothing moves.
        sight: The scene as last seen (looked at again after the move).
    """

    def __init__(self, services: Services, move: Move, sight: Sight) -> None:
        self.services = services
        self.move = move
        self.sight = sight
        self.result: SkillResult | None = None
        self._runner: SkillRunner | None = None
        self._releasing = False
        self._frame: CameraFrame | None = None
        self.arrived: bool | None = None
        """Whether the camera saw the moved object at its spot (None: nothing was moved)."""
        if move.name is not None and move.spot is not None:
            services.robot.believe(sight.scene, None, sight.props)
            self._runner = SkillRunner(services.robot.relocate(move.name, move.spot), services)

    def poll(self) -> bool:
        """Step the move; True once it is done and the table has been looked at again."""
        if self._runner is not None:
            result = self._runner.poll()
            if result is None:
                return False
            self._runner = None
            if not self._releasing:
                self.result = result
                if not result.success:  # set down whatever the hand still holds
                    self._releasing = True
                    self._runner = SkillRunner(self.services.robot.release(), self.services)
                    return False
            self._frame = self.services.robot.capture()
            return False
        if self._frame is not None:
            self.sight = self._look(self._frame)
            self._frame = None
        return True

    def _look(self, frame: CameraFrame) -> Sight:
        """Bind the frame after the move, the moved object expected at its spot.

        Whether it arrived is what the camera says (its new cluster within
        :data:`~toolsmith.manipulation.skills.relocate.ON_TARGET_M` of the spot), not the
        skill's own check: only then is the robot told the object lies there (``moved_to``).
        Otherwise the frame is bound again as if nothing had moved (the object found where it
        was, or not at all).
        """
        # imported here: the skills load pybullet, which building the tree must not
        from toolsmith.manipulation.skills.relocate import ON_TARGET_M

        name, spot, scene = self.move.name, self.move.spot, self.sight.scene
        if name is None or spot is None:
            return look_again(self.services, frame, scene, props_before=self.sight.props)
        sight = look_again(self.services, frame, scene, {name: spot}, self.sight.props)
        seen = sight.scene.get(name)
        self.arrived = bool(seen is not None and seen.in_view
                            and math.dist(seen.centroid[:2], spot) <= ON_TARGET_M)  # fmt: skip
        if self.arrived:
            self.services.robot.moved_to(name, spot)
            return sight
        return look_again(self.services, frame, scene, props_before=self.sight.props)

    def stop(self) -> None:
        """Stop a move that is still running (an abort)."""
        if self._runner is not None:
            self._runner.stop()
            self._runner = None
