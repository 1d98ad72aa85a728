"""The tool in the hand: the handle's bounded hand constraint, the virtual wrist and the join.

Holding. After the fingers close on the handle (with the grasper's finger-force check), a
``JOINT_FIXED`` constraint ties the handle to the hand's grasp frame (``panda_grasptarget``) at
their relative pose, with ``maxForce`` :attr:`SkillConfig.hand_force_n` (10 N, and 10 N m for
its angular rows). PyBullet friction grasps of tools that stick out 0.2 m from the fingers slip
and twist; the constraint stands for a firm grip that still gives way under more than 10 N. The
robot's links then stop colliding with the tool's bodies, so the fingers do not fight it.

Virtual wrist. The hand always points straight down (the Panda's best-conditioned posture over
the table); the arm does position and yaw. Tilts of the tool (pitch and roll about the grip
point, e.g. a screwdriver pointing down or a spatula turned over) are made by rotating the hand
constraint's child frame: the handle turns by a rotation ``W`` about the grasp point, expressed
in the hand frame, so ``T_handle = T_hand * W * G`` with ``G`` the grip at grasp time. Motions
time the wrist angle together with the arm's joints (an eighth column of the toppra path), so
its motion comes from the same trajectory. A real robot would regrasp or use a side grasp.

Join. ``attach`` fixes the action part to the handle at their current relative pose with a
``JOINT_FIXED`` constraint. Its ``maxForce`` is three times the join's strength, so PyBullet
does not cap the load below the strength; :meth:`HeldTool.monitor`, called every step, reads the
constraint force (``getConstraintState``), averages its magnitude over 50 ms (impacts last a
few milliseconds, and a real joint survives a blow), and above the strength removes the
constraint: the tool came apart. Torques are not compared (the joints are taken as torsionally
stiff); the handle and part stop colliding with each other once joined.

Letting go. :meth:`HeldTool.detach` undoes the join (the part is free and collides again; the
handle stays in the hand), :meth:`HeldTool.let_go` frees the handle too and opens the fingers.
:class:`~toolsmith.manipulation.skills.release.ReleaseSkill` uses both to set a tool down.
"""

from __future__ import annotations

import collections
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.manipulation.arm import PandaArm
from toolsmith.manipulation.skills.geometry import (
    IDENTITY_QUAT,
    Frame,
    Quat,
    Vec3,
    Vector,
    body_pose,
    matrix,
    quaternion,
)

LOAD_WINDOW_STEPS = 12
"""Steps (50 ms at 240 Hz) over which the join load is averaged before it is compared."""

SOLVER_MARGIN = 3.0
"""The join constraint's ``maxForce`` is this many times its strength."""


@dataclass(frozen=True)
class Join:
    """How the action part is fixed to the handle.

    Attributes:
        kind: ``"pierce"``, ``"grasp"`` or ``"magnetic"``.
        part_name: the action part.
        part_id: its body.
        strength_n: the load (N) above which the join comes apart.
        constraint_id: the ``JOINT_FIXED`` constraint.
    """

    kind: str
    part_name: str
    part_id: int
    strength_n: float
    constraint_id: int


class HeldTool:
    """A handle held in the hand, and once joined, the action part fixed to it."""

    def __init__(
        self, arm: PandaArm, handle_name: str, handle_id: int, hand_force_n: float
    ) -> None:
        """Tie the handle to the hand where it is now.

        Args:
            arm: the arm whose grasp frame holds the handle.
            handle_name: object name of the handle.
            handle_id: its body.
            hand_force_n: ``maxForce`` of the hand constraint (N and N m).
        """
        self.arm = arm
        self.client_id = arm.client_id
        self.handle_name = handle_name
        self.handle_id = handle_id
        self.hand_force_n = hand_force_n
        hand_position, hand_rotation = self._hand_link()
        handle = p.getBasePositionAndOrientation(handle_id, physicsClientId=self.client_id)
        grip = _relative(handle, (hand_position.tolist(), quaternion(hand_rotation)))
        self.grip_position: Vec3 = grip[0]
        self.grip_orientation: Quat = grip[1]
        self.hand_constraint = self._fix(arm.body_id, arm.ee_link, handle_id, grip, hand_force_n)
        self.wrist: Quat = IDENTITY_QUAT
        self.join: Join | None = None
        self.broken: str | None = None
        self.peak_load_n = 0.0
        self._part_pivot: Vec3 = (0.0, 0.0, 0.0)
        self._relative = np.eye(3)
        self._loads: collections.deque[float] = collections.deque(maxlen=LOAD_WINDOW_STEPS)
        self._ignored: set[tuple[int, int, int, int]] = set()
        self._released = False
        self._taken: dict[str, Frame] = {handle_name: body_pose(self.client_id, handle_id)}
        self._robot_pairs(handle_id, enable=False)
        _keep_awake(self.client_id, handle_id)

    def _fix(
        self,
        parent: int,
        parent_link: int,
        child: int,
        child_frame: tuple[Vec3, Quat],
        max_force_n: float,
        parent_frame: tuple[Vec3, Quat] = ((0.0, 0.0, 0.0), IDENTITY_QUAT),
    ) -> int:
        """Create a ``JOINT_FIXED`` constraint between the frames, limited to ``max_force_n``."""
        constraint = int(
            p.createConstraint(
                parent,
                parent_link,
                child,
                -1,
                p.JOINT_FIXED,
                [0.0, 0.0, 0.0],
                list(parent_frame[0]),
                list(child_frame[0]),
                list(parent_frame[1]),
                list(child_frame[1]),
                physicsClientId=self.client_id,
            )
        )
        p.changeConstraint(constraint, maxForce=max_force_n, physicsClientId=self.client_id)
        return constraint

    @property
    def part_id(self) -> int | None:
        """The action part's body once joined, else None."""
        return self.join.part_id if self.join is not None else None

    @property
    def taken_poses(self) -> Mapping[str, Frame]:
        """Object name -> its pose when taken: the handle's at the grasp, the part's at the join.

        A release puts them back there unless it is given other rest poses.
        """
        return MappingProxyType(self._taken)

    @property
    def body_ids(self) -> tuple[int, ...]:
        """The handle and (once joined) the action part."""
        return (self.handle_id,) if self.join is None else (self.handle_id, self.join.part_id)

    def _hand_link(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        state = p.getLinkState(
            self.arm.body_id,
            self.arm.ee_link,
            computeForwardKinematics=True,
            physicsClientId=self.client_id,
        )
        return np.asarray(state[0], dtype=np.float64), matrix(state[1])

    def hand_frame(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return the measured frame ``M = T_hand * W`` as (position (3,) m, rotation (3, 3)).

        The tool is rigid in ``M``: the handle's pose is ``M * G``.
        """
        position, rotation = self._hand_link()
        return position, rotation @ matrix(self.wrist)

    def set_wrist(self, wrist: Quat) -> None:
        """Turn the virtual wrist to ``wrist`` (x, y, z, w), a rotation in the hand frame."""
        self.wrist = wrist
        inverse = p.invertTransform([0.0, 0.0, 0.0], list(wrist))[1]
        child = p.multiplyTransforms(
            [0.0, 0.0, 0.0], list(self.grip_orientation), [0.0] * 3, inverse
        )[1]
        p.changeConstraint(
            self.hand_constraint,
            jointChildPivot=list(self.grip_position),
            jointChildFrameOrientation=list(child),
            maxForce=self.hand_force_n,
            physicsClientId=self.client_id,
        )

    def set_hand_force(self, force_n: float) -> None:
        """Change the hand constraint's ``maxForce`` (N and N m)."""
        self.hand_force_n = force_n
        p.changeConstraint(self.hand_constraint, maxForce=force_n, physicsClientId=self.client_id)

    def attach(
        self, kind: str, part_name: str, part_id: int, strength_n: float, pivot: Vector
    ) -> Join:
        """Fix ``part_id`` to the handle at their current relative pose and return the join.

        Args:
            kind: the attachment kind.
            part_name: the action part's name.
            part_id: its body.
            strength_n: the load above which the join comes apart, N.
            pivot: the world point where the two are joined (the constraint's frame origin).
        """
        cid = self.client_id
        handle = p.getBasePositionAndOrientation(self.handle_id, physicsClientId=cid)
        part = p.getBasePositionAndOrientation(part_id, physicsClientId=cid)
        in_handle = _local(handle, pivot)
        in_part = _local(part, pivot)
        relative = _relative(handle, part)[1]
        constraint = self._fix(
            self.handle_id,
            -1,
            part_id,
            (in_part, IDENTITY_QUAT),
            SOLVER_MARGIN * strength_n,
            parent_frame=(in_handle, relative),
        )
        self.ignore_pair(self.handle_id, part_id)
        self._robot_pairs(part_id, enable=False)
        _keep_awake(cid, part_id)
        self.join = Join(kind, part_name, part_id, strength_n, constraint)
        self._taken[part_name] = body_pose(cid, part_id)
        self._part_pivot = in_part
        self._relative = matrix(relative)
        self._loads.clear()
        return self.join

    def align(self, rotation_in_handle: NDArray[np.float64]) -> None:
        """Turn the joined part about the join's pivot to a new orientation.

        Args:
            rotation_in_handle: (3, 3) the part's orientation in the handle's frame, e.g. as
                closing jaws square it up.
        """
        assert self.join is not None
        p.changeConstraint(
            self.join.constraint_id,
            jointChildPivot=list(self._part_pivot),
            jointChildFrameOrientation=quaternion(rotation_in_handle.T @ self._relative),
            maxForce=SOLVER_MARGIN * self.join.strength_n,
            physicsClientId=self.client_id,
        )

    def part_in_handle(self) -> NDArray[np.float64]:
        """The joined part's measured orientation (3, 3) in the handle's frame."""
        assert self.join is not None
        handle = p.getBasePositionAndOrientation(self.handle_id, physicsClientId=self.client_id)
        part = p.getBasePositionAndOrientation(self.join.part_id, physicsClientId=self.client_id)
        return matrix(handle[1]).T @ matrix(part[1])

    def monitor(self) -> str | None:
        """Read the join's load after a physics step; break it above the strength.

        Returns:
            The reason the tool came apart, on the step it does, else None.
        """
        if self.join is None or self.broken is not None:
            return None
        state = p.getConstraintState(self.join.constraint_id, physicsClientId=self.client_id)
        self._loads.append(float(np.linalg.norm(state[:3])))
        load = sum(self._loads) / len(self._loads)
        self.peak_load_n = max(self.peak_load_n, load)
        if load <= self.join.strength_n:
            return None
        p.removeConstraint(self.join.constraint_id, physicsClientId=self.client_id)
        self.restore_pair(self.handle_id, self.join.part_id)
        self.broken = (
            f"came apart: {self.join.kind} join of {self.join.part_name} loaded with "
            f"{load:.1f} N > strength {self.join.strength_n:.1f} N"
        )
        return self.broken

    @property
    def ignored_pairs(self) -> frozenset[tuple[int, int, int, int]]:
        """The (body a, body b, link a, link b) pairs whose collisions the tool has turned off."""
        return frozenset(self._ignored)

    def ignore_pair(self, a: int, b: int, link_a: int = -1, link_b: int = -1) -> None:
        """Stop bodies ``a`` and ``b`` (base or given links) colliding until restored."""
        p.setCollisionFilterPair(a, b, link_a, link_b, 0, physicsClientId=self.client_id)
        self._ignored.add((a, b, link_a, link_b))

    def restore_pair(self, a: int, b: int, link_a: int = -1, link_b: int = -1) -> None:
        """Let bodies ``a`` and ``b`` collide again."""
        p.setCollisionFilterPair(a, b, link_a, link_b, 1, physicsClientId=self.client_id)
        self._ignored.discard((a, b, link_a, link_b))

    def _robot_pairs(self, body: int, enable: bool) -> None:
        robot = self.arm.body_id
        for link in range(-1, p.getNumJoints(robot, physicsClientId=self.client_id)):
            if enable:
                self.restore_pair(robot, body, link, -1)
            else:
                self.ignore_pair(robot, body, link, -1)

    def detach(self) -> Join | None:
        """Undo the join: the handle stays in the hand and the action part is free.

        The join's constraint goes (unless the tool came apart, which removed it already), the
        part collides with the handle and the robot again, and the join and ``broken`` are
        cleared: the held tool is the handle alone, and motions no longer stop on the old
        break. Read ``broken`` first to know whether it came apart.

        Returns:
            The join that was undone, or None when nothing was joined.
        """
        join = self.join
        if join is None:
            return None
        if self.broken is None:
            p.removeConstraint(join.constraint_id, physicsClientId=self.client_id)
        for a, b, link_a, link_b in list(self._ignored):
            if join.part_id in (a, b):
                self.restore_pair(a, b, link_a, link_b)
        self.join, self.broken = None, None
        self._part_pivot, self._relative = (0.0, 0.0, 0.0), np.eye(3)
        self._loads.clear()
        return join

    def release(self) -> None:
        """Remove every constraint and collision filter of the tool (it falls).

        The fingers keep their command; :meth:`let_go` also opens them. A second call does
        nothing.
        """
        if self._released:
            return
        self.detach()
        p.removeConstraint(self.hand_constraint, physicsClientId=self.client_id)
        for a, b, link_a, link_b in list(self._ignored):
            self.restore_pair(a, b, link_a, link_b)
        self._released = True

    def let_go(self) -> None:
        """Let go of the whole tool: :meth:`release` it and open the fingers.

        The caller steps the simulation (the fingers take a few tenths of a second to open)
        and forgets the tool (e.g. ``SkillContext.held = None``).
        """
        self.release()
        self.arm.open()

    @property
    def released(self) -> bool:
        """Whether the hand has let go of the tool (:meth:`release`)."""
        return self._released


def _keep_awake(client_id: int, body: int) -> None:
    """Wake ``body`` and stop it sleeping while it is part of the tool."""
    for state in (p.ACTIVATION_STATE_DISABLE_SLEEPING, p.ACTIVATION_STATE_WAKE_UP):
        p.changeDynamics(body, -1, activationState=state, physicsClientId=client_id)


def _relative(
    frame: tuple[Sequence[float], Sequence[float]], other: tuple[Sequence[float], Sequence[float]]
) -> tuple[Vec3, Quat]:
    """The pose ``other`` (position, quaternion) expressed in ``frame``."""
    inverse = p.invertTransform(frame[0], frame[1])
    position, orientation = p.multiplyTransforms(inverse[0], inverse[1], other[0], other[1])
    x, y, z = (float(v) for v in position)
    qx, qy, qz, qw = (float(v) for v in orientation)
    return (x, y, z), (qx, qy, qz, qw)


def _local(frame: tuple[Sequence[float], Sequence[float]], point: Vector) -> Vec3:
    """A world point in the frame (position, quaternion)."""
    return _relative(frame, ([float(v) for v in point], IDENTITY_QUAT))[0]
