"""Forward and inverse kinematics of the Panda end effector, and savers that undo trial moves."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from types import TracebackType

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.manipulation.arm import PandaArm
from toolsmith.worlds.pose import Pose

logger = logging.getLogger(__name__)

POSITION_TOLERANCE_M = 0.005
"""IK solutions must put the end effector within 5 mm of the target."""

ORIENTATION_TOLERANCE_RAD = math.radians(3.0)
"""IK solutions must orient the end effector within 3 degrees of the target."""

REFINED_POSITION_M = 0.0005
"""IK stops refining a solution once it is this close (m)."""


class JointStateSaver:
    """Context manager that restores every joint of a body and the base poses of other bodies.

    Cheap enough to wrap every trial IK or collision query; it restores positions and velocities.
    """

    def __init__(self, client_id: int, body_id: int, other_bodies: Sequence[int] = ()) -> None:
        """Remember which body's joints and which other bodies' base poses to restore.

        Args:
            client_id: PyBullet physics client id.
            body_id: body whose joint states are saved (the arm).
            other_bodies: bodies whose base pose and velocity are saved (e.g. a held object).
        """
        self.client_id = client_id
        self.body_id = body_id
        self.other_bodies = tuple(other_bodies)
        self._joints: list[tuple[int, float, float]] = []
        self._bases: list[tuple[int, object, object, object, object]] = []

    def __enter__(self) -> JointStateSaver:
        """Save the states."""
        cid = self.client_id
        count = p.getNumJoints(self.body_id, physicsClientId=cid)
        states = p.getJointStates(self.body_id, range(count), physicsClientId=cid)
        self._joints = [(j, s[0], s[1]) for j, s in enumerate(states)]
        self._bases = []
        for body in self.other_bodies:
            pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            lin, ang = p.getBaseVelocity(body, physicsClientId=cid)
            self._bases.append((body, pos, orn, lin, ang))
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        """Restore the saved states."""
        cid = self.client_id
        for joint, position, velocity in self._joints:
            p.resetJointState(self.body_id, joint, position, velocity, physicsClientId=cid)
        for body, pos, orn, lin, ang in self._bases:
            p.resetBasePositionAndOrientation(body, pos, orn, physicsClientId=cid)
            p.resetBaseVelocity(body, lin, ang, physicsClientId=cid)


class WorldSaver:
    """Context manager that restores the whole simulation with ``saveState``/``restoreState``."""

    def __init__(self, client_id: int) -> None:
        """Remember the client whose state is saved on entry."""
        self.client_id = client_id
        self._state_id = -1

    def __enter__(self) -> WorldSaver:
        """Save every body, joint and contact of the client."""
        self._state_id = p.saveState(physicsClientId=self.client_id)
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        """Restore the saved state and free it."""
        p.restoreState(stateId=self._state_id, physicsClientId=self.client_id)
        p.removeState(self._state_id, physicsClientId=self.client_id)


def current_end_effector_pose(arm: PandaArm) -> Pose:
    """Return the end-effector link frame pose in the world at the current joint state."""
    state = p.getLinkState(
        arm.body_id, arm.ee_link, computeForwardKinematics=True, physicsClientId=arm.client_id
    )
    return Pose(tuple(state[4]), tuple(state[5]))


def forward_kinematics(arm: PandaArm, q: NDArray[np.float64]) -> Pose:
    """Return the end-effector pose at configuration ``q`` (7,) rad without moving the arm."""
    with JointStateSaver(arm.client_id, arm.body_id):
        arm.set_joint_positions(q)
        return current_end_effector_pose(arm)


def pose_error(a: Pose, b: Pose) -> tuple[float, float]:
    """Return (position error in m, rotation angle between the orientations in rad)."""
    position_error = math.dist(a.position, b.position)
    dot = abs(sum(x * y for x, y in zip(a.quaternion, b.quaternion, strict=True)))
    return position_error, 2.0 * math.acos(min(1.0, dot))


def solve_ik(
    arm: PandaArm,
    target: Pose,
    seed: int = 0,
    restarts: int = 8,
    q_seed: NDArray[np.float64] | None = None,
    accept: Callable[[NDArray[np.float64]], bool] | None = None,
) -> NDArray[np.float64] | None:
    """Return arm joint positions (7,) rad that put the end effector at ``target``, or None.

    Tries ``q_seed`` (default: the current configuration), then HOME, then random
    configurations drawn from ``numpy.random.default_rng(seed)``. Each attempt runs PyBullet's
    damped least squares IK with the URDF limits, refines it a few times and keeps it only if
    forward kinematics confirms the tolerances, the limits hold, and ``accept`` (for example a
    collision check) agrees. The world is left as it was.

    Args:
        arm: the arm.
        target: wanted end-effector pose, world frame.
        seed: seed of the random restarts.
        restarts: number of random restarts after the two fixed seeds.
        q_seed: first starting configuration (7,) rad.
        accept: optional extra test of a candidate configuration.
    """
    rng = np.random.default_rng(seed)
    with JointStateSaver(arm.client_id, arm.body_id):
        first = arm.joint_positions() if q_seed is None else np.asarray(q_seed, dtype=np.float64)
        starts = [first, arm.home]
        starts += [rng.uniform(arm.lower_limits, arm.upper_limits) for _ in range(restarts)]
        for start in starts:
            q = _refine(arm, target, start)
            if q is not None and (accept is None or accept(q)):
                return q
    logger.debug("no IK solution for %s after %d starts", target, len(starts))
    return None


def _refine(
    arm: PandaArm, target: Pose, start: NDArray[np.float64], rounds: int = 6
) -> NDArray[np.float64] | None:
    """Run IK from ``start`` a few rounds and return the verified solution, or None."""
    movable = list(arm.movable_joints)
    arm_slots = [movable.index(j) for j in arm.joint_indices]
    lower = np.zeros(len(movable))
    upper = np.full(len(movable), 0.04)
    lower[arm_slots], upper[arm_slots] = arm.lower_limits, arm.upper_limits
    q = start
    best: NDArray[np.float64] | None = None
    for _ in range(rounds):
        rest = np.zeros(len(movable))
        rest[arm_slots] = q
        arm.set_joint_positions(q)
        solution = p.calculateInverseKinematics(
            arm.body_id,
            arm.ee_link,
            target.position,
            target.quaternion,
            lowerLimits=lower.tolist(),
            upperLimits=upper.tolist(),
            jointRanges=(upper - lower).tolist(),
            restPoses=rest.tolist(),
            maxNumIterations=200,
            residualThreshold=1e-6,
            physicsClientId=arm.client_id,
        )
        q = np.clip(np.array(solution)[arm_slots], arm.lower_limits, arm.upper_limits)
        arm.set_joint_positions(q)
        position_error, angle_error = pose_error(current_end_effector_pose(arm), target)
        if position_error < POSITION_TOLERANCE_M and angle_error < ORIENTATION_TOLERANCE_RAD:
            best = q
            if position_error < REFINED_POSITION_M:
                break
    return best
