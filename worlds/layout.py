"""The fixed tabletop layout: where the table, the Panda and the cameras stand, and its bodies.

The world frame has z up, its origin on the floor under the robot's base, and x pointing from
the robot across the table. Everything here is a constant so that scenario files, the world and
the tests agree on one geometry::

        y
        ^      +------------------ table top (z = 0.6 m) ------------------+
        |      |  x 0.15 .. 0.95 m, y -0.6 .. 0.6 m                        |
  robot o ---> x                                                camera  [>] looks back at
  (0, 0, 0.6)  |                                                 (1.15, 0, 1.3) (0.5, 0, 0.6)
               +-----------------------------------------------------------+

The Panda stands on a pedestal whose top is level with the table top, facing +x, so a point on
the table top at horizontal distance r from the base is at about sqrt(r^2 + 0.33^2) m from the
shoulder; its 0.855 m reach (plus the 0.1 m hand) covers r <= 0.8 m. Scenario objects are
placed inside :data:`WORKSPACE_RADIUS_M` of the base.
"""

from __future__ import annotations

import math

import pybullet as p
import pybullet_data

TABLE_TOP_Z_M = 0.6
"""Height of the table top above the floor (m)."""

TABLE_SIZE_M: tuple[float, float, float] = (0.8, 1.2, TABLE_TOP_Z_M)
"""Table extent along x, y and z (m): a solid static box standing on the floor."""

TABLE_CENTER_XY_M: tuple[float, float] = (0.55, 0.0)
"""Centre of the table top in x and y (m); its near edge is 0.15 m in front of the robot base."""

TABLE_FRICTION = 0.6
"""Lateral friction coefficient of the table top (varnished wood)."""

PEDESTAL_SIZE_M: tuple[float, float, float] = (0.24, 0.24, TABLE_TOP_Z_M)
"""The robot's pedestal, a static box centred under the base (m)."""

ROBOT_BASE_POSITION_M: tuple[float, float, float] = (0.0, 0.0, TABLE_TOP_Z_M)
"""Panda base (``panda_link0``) position; the base is not rotated, so the arm faces +x."""

ROBOT_BASE_QUATERNION: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
"""Panda base orientation (x, y, z, w)."""

PANDA_URDF = "franka_panda/panda.urdf"
"""The Panda model, relative to ``pybullet_data``; loaded with ``useFixedBase=True``."""

PANDA_HOME_RAD: tuple[float, ...] = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
"""Initial arm configuration (Franka's 'ready' pose), joints 1-7 in rad."""

PANDA_FINGER_OPEN_M = 0.04
"""Initial opening of each finger joint (m): the gripper starts fully open."""

PANDA_HOLD_FORCES: tuple[float, ...] = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
"""Joint torques (N m) the position motors may use to hold the home pose (Franka limits)."""

WORKSPACE_RADIUS_M = 0.78
"""Objects must stand within this horizontal distance of the robot base to be reachable."""

CAMERA_EYE_M: tuple[float, float, float] = (1.15, 0.0, 1.3)
"""Position of the fixed RGB-D camera: 0.2 m beyond the far edge of the table, 0.7 m above it,
0.95 m from the table centre (the D435's depth noise is about 2 mm there)."""

CAMERA_TARGET_M: tuple[float, float, float] = (0.5, 0.0, TABLE_TOP_Z_M)
"""The point the fixed camera looks at: the middle of the objects' area on the table top."""

OVERVIEW_EYE_M: tuple[float, float, float] = (1.5, -1.2, 1.55)
"""Position of the snapshot's overview camera, off the table's far corner on the -y side."""

OVERVIEW_TARGET_M: tuple[float, float, float] = (0.42, 0.0, 0.72)
"""The point the overview camera looks at: between the robot and the table centre."""


def table_top_bounds_m() -> tuple[float, float, float, float]:
    """Return the table top's extent as ``(x_min, x_max, y_min, y_max)`` in metres."""
    half_x, half_y = TABLE_SIZE_M[0] / 2, TABLE_SIZE_M[1] / 2
    cx, cy = TABLE_CENTER_XY_M
    return (cx - half_x, cx + half_x, cy - half_y, cy + half_y)


def is_on_table(x: float, y: float, margin_m: float = 0.0) -> bool:
    """Return whether (x, y) lies on the table top, at least ``margin_m`` inside its edges."""
    x_min, x_max, y_min, y_max = table_top_bounds_m()
    return x_min + margin_m <= x <= x_max - margin_m and y_min + margin_m <= y <= y_max - margin_m


def is_reachable(x: float, y: float) -> bool:
    """Return whether (x, y) is within :data:`WORKSPACE_RADIUS_M` of the robot base."""
    bx, by, _ = ROBOT_BASE_POSITION_M
    return math.hypot(x - bx, y - by) <= WORKSPACE_RADIUS_M


def build_fixed_scene(client_id: int) -> tuple[int, int, int]:
    """Load the floor, the table, the pedestal and the Panda (in its home pose) into a client.

    Returns:
        The plane, table and robot body ids.
    """
    p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client_id)
    return (*_load_static(client_id), _load_robot(client_id))


def _static_box(
    client_id: int,
    size: tuple[float, float, float],
    centre: tuple[float, float, float],
    rgba: tuple[float, float, float, float],
) -> int:
    """Create a static box body of full ``size`` (m) centred at ``centre``."""
    half = [s / 2 for s in size]
    collision = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client_id)
    visual = p.createVisualShape(
        p.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=client_id
    )
    return int(p.createMultiBody(0.0, collision, visual, centre, physicsClientId=client_id))


def _load_static(client_id: int) -> tuple[int, int]:
    """Load the floor, the table and the robot's pedestal; return the plane and table ids."""
    plane_id = int(p.loadURDF("plane.urdf", physicsClientId=client_id))
    size = TABLE_SIZE_M
    centre = (*TABLE_CENTER_XY_M, size[2] / 2)
    table_id = _static_box(client_id, size, centre, (0.72, 0.56, 0.38, 1.0))
    p.changeDynamics(table_id, -1, lateralFriction=TABLE_FRICTION, physicsClientId=client_id)
    base_x, base_y, _ = ROBOT_BASE_POSITION_M
    pedestal = PEDESTAL_SIZE_M
    _static_box(client_id, pedestal, (base_x, base_y, pedestal[2] / 2), (0.3, 0.3, 0.32, 1.0))
    return plane_id, table_id


def _load_robot(client_id: int) -> int:
    """Load the Panda at its base pose, reset it to home and hold it there with its motors."""
    robot_id = int(
        p.loadURDF(
            PANDA_URDF,
            ROBOT_BASE_POSITION_M,
            ROBOT_BASE_QUATERNION,
            useFixedBase=True,
            physicsClientId=client_id,
        )
    )
    names = {
        p.getJointInfo(robot_id, j, physicsClientId=client_id)[1].decode(): j
        for j in range(p.getNumJoints(robot_id, physicsClientId=client_id))
    }
    arm = [names[f"panda_joint{i}"] for i in range(1, 8)]
    fingers = [names["panda_finger_joint1"], names["panda_finger_joint2"]]
    targets = [*PANDA_HOME_RAD, PANDA_FINGER_OPEN_M, PANDA_FINGER_OPEN_M]
    for joint, target in zip(arm + fingers, targets, strict=True):
        p.resetJointState(robot_id, joint, target, physicsClientId=client_id)
    p.setJointMotorControlArray(
        robot_id,
        arm + fingers,
        p.POSITION_CONTROL,
        targetPositions=targets,
        forces=[*PANDA_HOLD_FORCES, 20.0, 20.0],
        physicsClientId=client_id,
    )
    return robot_id
