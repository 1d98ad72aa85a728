"""A plane and a Panda in a DIRECT PyBullet client, shared by the manipulation tests."""

from __future__ import annotations

from dataclasses import dataclass

import pybullet as p
import pybullet_data

from toolsmith.manipulation.arm import PandaArm

SIM_DT = 1.0 / 240.0


@dataclass
class Scene:
    client_id: int
    plane_id: int
    arm: PandaArm

    def add_box(
        self,
        half_extents: tuple[float, float, float],
        position: tuple[float, float, float],
        mass: float = 0.0,
        friction: float = 0.8,
    ) -> int:
        cid = self.client_id
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half_extents, physicsClientId=cid)
        body = p.createMultiBody(mass, shape, -1, position, physicsClientId=cid)
        p.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=cid)
        return body


def open_scene() -> Scene:
    """Connect DIRECT, load plane and Panda (HOME, fingers open), gravity, 1/240 s steps."""
    cid = p.connect(p.DIRECT)
    p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
    p.setGravity(0.0, 0.0, -9.81, physicsClientId=cid)
    p.setTimeStep(SIM_DT, physicsClientId=cid)
    plane = p.loadURDF("plane.urdf", physicsClientId=cid)
    robot = p.loadURDF("franka_panda/panda.urdf", useFixedBase=True, physicsClientId=cid)
    arm = PandaArm(cid, robot)
    arm.set_joint_positions(arm.home)
    arm.set_finger_positions(0.04)
    arm.hold(arm.home)
    arm.open()
    return Scene(cid, plane, arm)
