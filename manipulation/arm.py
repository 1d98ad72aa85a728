"""The Franka Panda of a loaded PyBullet body: joints, limits, home pose and gripper commands."""

from __future__ import annotations

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.manipulation.errors import ManipulationError

ARM_JOINT_NAMES: tuple[str, ...] = tuple(f"panda_joint{i}" for i in range(1, 8))
"""The seven arm joints, base to wrist."""

FINGER_JOINT_NAMES: tuple[str, str] = ("panda_finger_joint1", "panda_finger_joint2")
"""Left and right finger joints (prismatic, 0 to 0.04 m each)."""

END_EFFECTOR_LINKS: tuple[str, ...] = ("panda_grasptarget", "panda_hand")
"""Preferred end-effector links: the point between the fingertips, else the hand flange."""

VELOCITY_LIMITS: tuple[float, ...] = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)
"""Franka datasheet joint velocity limits in rad/s (equal to the URDF's)."""

ACCELERATION_LIMITS: tuple[float, ...] = (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)
"""Franka datasheet joint acceleration limits in rad/s^2."""

JERK_LIMITS: tuple[float, ...] = (7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0)
"""Franka datasheet joint jerk limits in rad/s^3."""

HOME: tuple[float, ...] = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
"""Franka's 'ready' configuration in rad: gripper down in front of the base."""

FINGER_OPEN_M = 0.04
"""Finger joint position when fully open, per finger (m)."""


class PandaArm:
    """Joint bookkeeping and low-level commands for a Panda loaded from pybullet_data.

    The arm loads nothing: pass the client and the body of ``franka_panda/panda.urdf`` loaded with
    ``useFixedBase=True``. It only adds one gear constraint that couples the fingers. Arrays
    returned are float64 copies, one value per arm joint, in the order of ``joint_names``.
    """

    def __init__(self, client_id: int, body_id: int) -> None:
        """Read joint indices, limits and the end-effector link from the loaded body.

        Args:
            client_id: PyBullet physics client id.
            body_id: the Panda body unique id.

        Raises:
            ManipulationError: when a Panda joint or link is missing from the body.
        """
        self.client_id = client_id
        self.body_id = body_id
        joints, links = self._read_joint_table()
        self.joint_indices: tuple[int, ...] = tuple(_lookup(joints, n) for n in ARM_JOINT_NAMES)
        self.finger_indices: tuple[int, int] = (
            _lookup(joints, FINGER_JOINT_NAMES[0]),
            _lookup(joints, FINGER_JOINT_NAMES[1]),
        )
        found = [links[name] for name in END_EFFECTOR_LINKS if name in links]
        if not found:
            raise ManipulationError(f"body {body_id}: none of the links {END_EFFECTOR_LINKS}")
        self.ee_link: int = found[0]
        self.joint_names: tuple[str, ...] = ARM_JOINT_NAMES
        self.link_indices: dict[str, int] = links
        infos = [p.getJointInfo(body_id, j, physicsClientId=client_id) for j in self.joint_indices]
        self._lower = np.array([info[8] for info in infos], dtype=np.float64)
        self._upper = np.array([info[9] for info in infos], dtype=np.float64)
        self._max_forces = np.array([info[10] for info in infos], dtype=np.float64)
        self.movable_joints: tuple[int, ...] = tuple(
            j
            for j in range(p.getNumJoints(body_id, physicsClientId=client_id))
            if p.getJointInfo(body_id, j, physicsClientId=client_id)[3] > -1
        )
        self._couple_fingers()

    def _couple_fingers(self) -> None:
        """Tie the fingers together with a gear constraint, once per body.

        The URDF's second finger mimics the first, but PyBullet ignores ``<mimic>``; without the
        coupling two force-limited fingers squeeze with equal force wherever they are, so a held
        body drifts sideways between them.
        """
        cid, left, right = self.client_id, *self.finger_indices
        for k in range(p.getNumConstraints(physicsClientId=cid)):
            info = p.getConstraintInfo(
                p.getConstraintUniqueId(k, physicsClientId=cid), physicsClientId=cid
            )
            if info[0] == self.body_id and info[1] == left and info[3] == right:
                return
        gear = p.createConstraint(
            self.body_id,
            left,
            self.body_id,
            right,
            p.JOINT_GEAR,
            (1.0, 0.0, 0.0),
            (0.0, 0.0, 0.0),
            (0.0, 0.0, 0.0),
            physicsClientId=cid,
        )
        p.changeConstraint(gear, gearRatio=-1.0, erp=0.1, maxForce=50.0, physicsClientId=cid)

    def _read_joint_table(self) -> tuple[dict[str, int], dict[str, int]]:
        joints: dict[str, int] = {}
        links: dict[str, int] = {}
        for j in range(p.getNumJoints(self.body_id, physicsClientId=self.client_id)):
            info = p.getJointInfo(self.body_id, j, physicsClientId=self.client_id)
            joints[info[1].decode()] = j
            links[info[12].decode()] = j
        return joints, links

    @property
    def dof(self) -> int:
        """Number of arm joints (7)."""
        return len(self.joint_indices)

    @property
    def lower_limits(self) -> NDArray[np.float64]:
        """Joint position lower limits from the URDF, (7,) rad."""
        return self._lower.copy()

    @property
    def upper_limits(self) -> NDArray[np.float64]:
        """Joint position upper limits from the URDF, (7,) rad."""
        return self._upper.copy()

    @property
    def max_forces(self) -> NDArray[np.float64]:
        """Joint effort limits from the URDF, (7,) Nm (87 for joints 1-4, 12 for 5-7)."""
        return self._max_forces.copy()

    @property
    def velocity_limits(self) -> NDArray[np.float64]:
        """Joint velocity limits, (7,) rad/s."""
        return np.array(VELOCITY_LIMITS, dtype=np.float64)

    @property
    def acceleration_limits(self) -> NDArray[np.float64]:
        """Joint acceleration limits, (7,) rad/s^2."""
        return np.array(ACCELERATION_LIMITS, dtype=np.float64)

    @property
    def jerk_limits(self) -> NDArray[np.float64]:
        """Joint jerk limits, (7,) rad/s^3."""
        return np.array(JERK_LIMITS, dtype=np.float64)

    @property
    def home(self) -> NDArray[np.float64]:
        """The HOME configuration, (7,) rad."""
        return np.array(HOME, dtype=np.float64)

    def within_limits(self, q: NDArray[np.float64], tol: float = 1e-9) -> bool:
        """Return whether ``q`` (7,) rad lies inside the URDF position limits."""
        return bool(np.all(q >= self._lower - tol) and np.all(q <= self._upper + tol))

    def joint_positions(self) -> NDArray[np.float64]:
        """Return the measured arm joint positions, (7,) rad."""
        states = p.getJointStates(self.body_id, self.joint_indices, physicsClientId=self.client_id)
        return np.array([s[0] for s in states], dtype=np.float64)

    def joint_velocities(self) -> NDArray[np.float64]:
        """Return the measured arm joint velocities, (7,) rad/s."""
        states = p.getJointStates(self.body_id, self.joint_indices, physicsClientId=self.client_id)
        return np.array([s[1] for s in states], dtype=np.float64)

    def set_joint_positions(self, q: NDArray[np.float64] | tuple[float, ...]) -> None:
        """Reset the arm joints to ``q`` (7,) rad with zero velocity (planning only, not physics).

        Raises:
            ValueError: when ``q`` does not have one value per arm joint.
        """
        values = np.asarray(q, dtype=np.float64)
        if values.shape != (self.dof,):
            raise ValueError(f"expected {self.dof} joint positions, got shape {values.shape}")
        for joint, value in zip(self.joint_indices, values, strict=True):
            p.resetJointState(
                self.body_id, joint, float(value), 0.0, physicsClientId=self.client_id
            )

    def finger_positions(self) -> tuple[float, float]:
        """Return the two finger joint positions in m (0 closed, 0.04 open)."""
        states = p.getJointStates(self.body_id, self.finger_indices, physicsClientId=self.client_id)
        return float(states[0][0]), float(states[1][0])

    def set_finger_positions(self, width_each_m: float) -> None:
        """Reset both fingers to ``width_each_m`` with zero velocity (planning only)."""
        for joint in self.finger_indices:
            p.resetJointState(
                self.body_id, joint, width_each_m, 0.0, physicsClientId=self.client_id
            )

    def open(self, force_n: float = 20.0) -> None:
        """Command both fingers to the open position (position control, force limited).

        The command persists; the caller steps the simulation.
        """
        p.setJointMotorControlArray(
            self.body_id,
            self.finger_indices,
            p.POSITION_CONTROL,
            targetPositions=[FINGER_OPEN_M, FINGER_OPEN_M],
            forces=[force_n, force_n],
            physicsClientId=self.client_id,
        )

    def close(self, force_n: float = 20.0, speed_m_s: float = 0.05) -> None:
        """Command both fingers to close with at most ``force_n`` each (velocity control).

        A velocity motor with a force limit closes until blocked and then squeezes with
        ``force_n``: force control of the grip. The command persists; the caller steps.
        """
        p.setJointMotorControlArray(
            self.body_id,
            self.finger_indices,
            p.VELOCITY_CONTROL,
            targetVelocities=[-speed_m_s, -speed_m_s],
            forces=[force_n, force_n],
            physicsClientId=self.client_id,
        )

    def hold(self, q: NDArray[np.float64]) -> None:
        """Command the arm joints to hold ``q`` (7,) rad: position control at the URDF forces."""
        p.setJointMotorControlArray(
            self.body_id,
            self.joint_indices,
            p.POSITION_CONTROL,
            targetPositions=[float(v) for v in q],
            targetVelocities=[0.0] * self.dof,
            forces=[float(f) for f in self._max_forces],
            physicsClientId=self.client_id,
        )


def _lookup(joints: dict[str, int], name: str) -> int:
    if name not in joints:
        raise ManipulationError(f"Panda joint {name!r} missing (joints: {', '.join(joints)})")
    return joints[name]
