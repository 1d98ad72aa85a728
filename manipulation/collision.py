"""Collision checks of arm configurations and joint-space segments against obstacle bodies."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.manipulation.arm import PandaArm
from toolsmith.manipulation.kinematics import JointStateSaver

DEFAULT_STEP_RAD = 0.05
"""Default resolution of segment checks: no joint moves more than this (rad) between checks."""


@dataclass(frozen=True)
class Attachment:
    """A body rigidly held by an arm link (e.g. an object in the gripper).

    Attributes:
        body_id: the held body.
        link_index: the arm link that holds it.
        position_in_link: body base position in the link frame, m.
        quaternion_in_link: body base orientation in the link frame, (x, y, z, w).
    """

    body_id: int
    link_index: int
    position_in_link: tuple[float, float, float]
    quaternion_in_link: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        """Check the transform's lengths."""
        if len(self.position_in_link) != 3 or len(self.quaternion_in_link) != 4:
            raise ValueError("attachment: expected 3 position and 4 quaternion values")

    @classmethod
    def from_current(cls, arm: PandaArm, body_id: int, link_index: int | None = None) -> Attachment:
        """Record where ``body_id`` is now relative to ``link_index`` (default: end effector)."""
        link = arm.ee_link if link_index is None else link_index
        cid = arm.client_id
        state = p.getLinkState(
            arm.body_id, link, computeForwardKinematics=True, physicsClientId=cid
        )
        body_pos, body_orn = p.getBasePositionAndOrientation(body_id, physicsClientId=cid)
        inv_pos, inv_orn = p.invertTransform(state[4], state[5])
        rel_pos, rel_orn = p.multiplyTransforms(inv_pos, inv_orn, body_pos, body_orn)
        return cls(body_id, link, _vec3(rel_pos), _quat(rel_orn))

    def place(self, arm: PandaArm) -> None:
        """Reset the held body to follow its link at the arm's current (reset) configuration."""
        cid = arm.client_id
        state = p.getLinkState(
            arm.body_id, self.link_index, computeForwardKinematics=True, physicsClientId=cid
        )
        pos, orn = p.multiplyTransforms(
            state[4], state[5], self.position_in_link, self.quaternion_in_link
        )
        p.resetBasePositionAndOrientation(self.body_id, pos, orn, physicsClientId=cid)


class CollisionChecker:
    """Decides whether arm configurations are free of obstacles and of self-collision.

    A configuration collides when an arm link other than the fixed base, or an attached body,
    is closer than ``margin_m`` to an obstacle, or when two non-adjacent arm links touch.
    Queries reset the arm (and attached bodies) and restore them afterwards.
    """

    def __init__(
        self,
        client_id: int,
        arm: PandaArm,
        obstacles: Sequence[int],
        attached: Sequence[Attachment] = (),
        margin_m: float = 0.005,
        self_collision: bool = True,
    ) -> None:
        """Prepare the link pairs to test.

        Args:
            client_id: PyBullet physics client id.
            arm: the arm.
            obstacles: body ids that the arm and attached bodies must keep clear of.
            attached: bodies carried by the arm; they are tested against obstacles only.
            margin_m: clearance required between the arm or attached bodies and obstacles, m.
            self_collision: whether to test non-adjacent arm link pairs.

        Raises:
            ValueError: on a negative margin or an obstacle that is also attached or the arm.
        """
        if margin_m < 0.0:
            raise ValueError(f"margin_m must be >= 0, got {margin_m}")
        held = {a.body_id for a in attached}
        clash = [b for b in obstacles if b in held or b == arm.body_id]
        if clash:
            raise ValueError(f"bodies {clash} are both obstacles and the arm or attached")
        self.client_id = client_id
        self.arm = arm
        self.obstacles = tuple(obstacles)
        self.attached = tuple(attached)
        self.margin_m = margin_m
        self.self_pairs = _self_collision_pairs(client_id, arm.body_id) if self_collision else ()

    def is_free(self, q: NDArray[np.float64]) -> bool:
        """Return whether configuration ``q`` (7,) rad is collision free."""
        with self._saver():
            return self._free_at(q)

    def path_is_free(
        self, q0: NDArray[np.float64], q1: NDArray[np.float64], step_rad: float = DEFAULT_STEP_RAD
    ) -> bool:
        """Return whether every configuration on the straight segment q0 -> q1 is free.

        The segment is checked at both ends and at points no more than ``step_rad`` apart in
        every joint.
        """
        with self._saver():
            return all(self._free_at(q) for q in interpolate(q0, q1, step_rad))

    def configurations_are_free(self, qs: NDArray[np.float64]) -> bool:
        """Return whether every row of ``qs`` (N, 7) rad is collision free."""
        with self._saver():
            return all(self._free_at(q) for q in qs)

    def _saver(self) -> JointStateSaver:
        return JointStateSaver(self.client_id, self.arm.body_id, [a.body_id for a in self.attached])

    def _free_at(self, q: NDArray[np.float64]) -> bool:
        self.arm.set_joint_positions(q)
        for attachment in self.attached:
            attachment.place(self.arm)
        cid, robot = self.client_id, self.arm.body_id
        for obstacle in self.obstacles:
            points = p.getClosestPoints(robot, obstacle, self.margin_m, physicsClientId=cid)
            if any(point[3] != -1 for point in points):
                return False
            for attachment in self.attached:
                if p.getClosestPoints(
                    attachment.body_id, obstacle, self.margin_m, physicsClientId=cid
                ):
                    return False
        return not any(
            p.getClosestPoints(robot, robot, 0.0, a, b, physicsClientId=cid)
            for a, b in self.self_pairs
        )


def interpolate(
    q0: NDArray[np.float64], q1: NDArray[np.float64], step_rad: float = DEFAULT_STEP_RAD
) -> NDArray[np.float64]:
    """Return configurations (N, dof) from q0 to q1 inclusive, at most ``step_rad`` apart per joint.

    Raises:
        ValueError: when ``step_rad`` is not positive.
    """
    if step_rad <= 0.0:
        raise ValueError(f"step_rad must be > 0, got {step_rad}")
    start, end = np.asarray(q0, dtype=np.float64), np.asarray(q1, dtype=np.float64)
    count = max(1, int(np.ceil(np.max(np.abs(end - start)) / step_rad)))
    fractions = np.linspace(0.0, 1.0, count + 1)[:, None]
    return start + fractions * (end - start)


def _self_collision_pairs(client_id: int, body_id: int) -> tuple[tuple[int, int], ...]:
    """Link pairs with collision geometry that are neither rigidly joined nor adjacent.

    Links joined by fixed joints form one rigid group; groups joined by one moving joint are
    adjacent and always touch at the joint. Two links of the same parent group (the fingers)
    also count as adjacent: they are meant to touch when the gripper is closed.
    """
    count = p.getNumJoints(body_id, physicsClientId=client_id)
    infos = [p.getJointInfo(body_id, j, physicsClientId=client_id) for j in range(count)]
    parent = {j: infos[j][16] for j in range(count)}

    def group(link: int) -> int:
        while link != -1 and infos[link][2] == p.JOINT_FIXED:
            link = parent[link]
        return link

    def parent_group(link: int) -> int:
        root = group(link)
        return -2 if root == -1 else group(parent[root])

    links = [
        link
        for link in range(-1, count)
        if p.getCollisionShapeData(body_id, link, physicsClientId=client_id)
    ]
    pairs = []
    for a, b in itertools.combinations(links, 2):
        ga, gb = group(a), group(b)
        if ga == gb or parent_group(a) == gb or parent_group(b) == ga:
            continue
        if parent_group(a) == parent_group(b) and parent_group(a) != -2:
            continue
        pairs.append((a, b))
    return tuple(pairs)


def _vec3(values: Sequence[float]) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))


def _quat(values: Sequence[float]) -> tuple[float, float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]), float(values[3]))
