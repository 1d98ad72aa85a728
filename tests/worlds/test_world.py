"""The tabletop world: layout, objects on the table, clearance errors, closing and determinism."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p
import pytest

from toolsmith.worlds import layout
from toolsmith.worlds.camera import CameraIntrinsics, depth_to_points
from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.placement import body_aabb
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.scenario import DEFAULT_SCENARIO, builtin_scenarios, load_scenario
from toolsmith.worlds.world import TIME_STEP_S, World, WorldConfig

FAST = WorldConfig(
    settle_s=0.0, intrinsics=CameraIntrinsics.from_vertical_fov(width=160, height=120)
)


def write_scenario(
    tmp_path: Path, objects: list[dict[str, Any]], props: list[Any] | None = None
) -> Path:
    data = {
        "name": "test-drop",
        "domain": "cooking",
        "seed": 4,
        "task": {"tool": "flip", "description": "Drop things."},
        "objects": objects,
        "props": props or [],
    }
    path = tmp_path / "drop.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def test_default_world_has_the_documented_layout() -> None:
    with World.create(DEFAULT_SCENARIO) as world:
        client = world.client_id
        assert list(world.bodies) == list(world.scenario.object_names)
        table_low, table_high = p.getAABB(world.table_id, physicsClientId=client)
        assert table_high[2] == pytest.approx(layout.TABLE_TOP_Z_M)
        assert (table_high[0] - table_low[0], table_high[1] - table_low[1]) == pytest.approx(
            (0.8, 1.2)
        )
        # PyBullet reports the base's centre of mass; the link's mesh starts at the URDF origin.
        base, _ = p.getBasePositionAndOrientation(world.robot_id, physicsClientId=client)
        assert base[:2] == pytest.approx(layout.ROBOT_BASE_POSITION_M[:2])
        base_low, _ = p.getAABB(world.robot_id, -1, physicsClientId=client)
        assert base_low[2] == pytest.approx(layout.TABLE_TOP_Z_M, abs=0.01)
        assert p.getNumJoints(world.robot_id, physicsClientId=client) == 12
        joints = [p.getJointState(world.robot_id, j, physicsClientId=client)[0] for j in range(7)]
        np.testing.assert_allclose(joints, layout.PANDA_HOME_RAD, atol=0.01)
        np.testing.assert_allclose(world.camera.T_world_camera[:3, 3], layout.CAMERA_EYE_M)
        assert [prop.kind for prop in world.props] == ["pan"]
        assert world.sim_time_s > 0


@pytest.mark.parametrize("name", sorted(builtin_scenarios()))
def test_builtin_objects_rest_on_the_table_in_view(name: str) -> None:
    with World.create(name, config=FAST) as world:
        world.settle(1.0)
        K = world.camera.intrinsics.K
        T_camera_world = np.linalg.inv(world.camera.T_world_camera)
        for (object_name, body), placed in zip(
            world.bodies.items(), world.scenario.objects, strict=True
        ):
            low, _ = body_aabb(world.client_id, body)
            assert layout.TABLE_TOP_Z_M - 0.003 < low[2] < layout.TABLE_TOP_Z_M + 0.005, object_name
            position, _ = p.getBasePositionAndOrientation(body, physicsClientId=world.client_id)
            assert np.hypot(*np.subtract(position[:2], placed.pose.position[:2])) < 0.005, (
                object_name
            )
            camera_point = T_camera_world[:3, :3] @ position + T_camera_world[:3, 3]
            u, v, _ = K @ (camera_point / camera_point[2])
            assert 0 <= u < 160 and 0 <= v < 120, object_name


def test_the_camera_sees_objects_above_the_table() -> None:
    with World.create(DEFAULT_SCENARIO, config=FAST) as world:
        points = depth_to_points(world.camera.capture())
        on_table = points[(points[:, 2] > layout.TABLE_TOP_Z_M - 0.01) & (points[:, 2] < 0.8)]
        assert (on_table[:, 2] > layout.TABLE_TOP_Z_M + 0.03).sum() > 50


def test_close_is_idempotent_and_the_context_manager_closes() -> None:
    world = World.create(DEFAULT_SCENARIO, config=FAST)
    client = world.client_id
    world.close()
    world.close()
    assert world.closed and not p.isConnected(physicsClientId=client)
    with World.create(DEFAULT_SCENARIO, config=FAST) as other:
        assert p.isConnected(physicsClientId=other.client_id)
    assert other.closed


def test_step_counts_simulated_time_and_settle_stops_at_rest() -> None:
    with World.create(DEFAULT_SCENARIO, config=FAST) as world:
        world.step(24)
        assert world.sim_time_s == pytest.approx(24 * TIME_STEP_S)
        spent = world.settle(5.0)
        assert 0 < spent < 5.0


def drop_objects(tmp_path: Path) -> Path:
    return write_scenario(
        tmp_path,
        [
            {"name": "metal_square", "x": 0.4, "y": 0.1, "z": 0.7, "quaternion": [0.2, 0, 0, 1]},
            {"name": "coin", "x": 0.5, "y": 0.25, "z": 0.68},
            {"name": "purple_block", "x": 0.55, "y": -0.1, "z": 0.75, "yaw_deg": 20},
        ],
    )


def run_drop(path: Path, seed: int | None = None, jitter_m: float = 0.0) -> tuple[str, str]:
    config = WorldConfig(settle_s=0.0, pose_jitter_m=jitter_m)
    with World.create(path, seed=seed, config=config) as world:
        before = world.state_hash()
        world.step(240)
        return before, world.state_hash()


def test_same_scenario_and_seed_give_the_same_physics(tmp_path: Path) -> None:
    path = drop_objects(tmp_path)
    first, second = run_drop(path), run_drop(path)
    assert first == second
    assert first[0] != first[1]  # the objects fell
    # Without jitter the seed changes only the camera noise, not the physics.
    assert run_drop(path, seed=99) == first


def test_jitter_follows_the_seed(tmp_path: Path) -> None:
    path = drop_objects(tmp_path)
    assert run_drop(path, seed=1, jitter_m=0.01) == run_drop(path, seed=1, jitter_m=0.01)
    assert run_drop(path, seed=1, jitter_m=0.01)[1] != run_drop(path, seed=2, jitter_m=0.01)[1]


def test_overlapping_objects_are_named(tmp_path: Path) -> None:
    path = write_scenario(
        tmp_path,
        [{"name": "metal_square", "x": 0.4, "y": 0.1}, {"name": "coin", "x": 0.41, "y": 0.1}],
    )
    with pytest.raises(
        ScenarioError,
        match=r"^drop\.json: objects\[0\] \(metal_square\): overlaps objects\[1\] \(coin\)",
    ):
        World.create(path, config=FAST)


def test_objects_too_close_to_a_prop_are_named(tmp_path: Path) -> None:
    props = [{"kind": "pan", "x": 0.5, "y": -0.3}]
    objects = [{"name": "purple_block", "x": 0.5, "y": -0.16}, {"name": "coin", "x": 0.4, "y": 0.3}]
    path = write_scenario(tmp_path, objects, props)
    with pytest.raises(
        ScenarioError, match=r"objects\[0\] \(purple_block\): .* props\[0\] \(pan\)"
    ):
        World.create(path, config=FAST)


def test_unknown_objects_and_bad_prop_parameters_name_the_field(tmp_path: Path) -> None:
    objects = [{"name": "unobtainium", "x": 0.4, "y": 0.1}, {"name": "coin", "x": 0.4, "y": 0.3}]
    path = write_scenario(tmp_path, objects)
    with pytest.raises(
        ScenarioError, match=r"^drop\.json: objects\[0\]\.name: unknown object 'unobtainium'"
    ):
        World.create(path, config=FAST)
    props = [{"kind": "pan", "x": 0.5, "y": -0.3, "parameters": {"pan_radius_m": -1}}]
    path = write_scenario(tmp_path, [*objects[1:], {"name": "tongs", "x": 0.5, "y": 0.1}], props)
    with pytest.raises(ScenarioError, match=r"^drop\.json: props\[0\]"):
        World.create(path, config=FAST)


def test_objects_spawned_inside_the_table_are_named(tmp_path: Path) -> None:
    objects = [
        {"name": "coin", "x": 0.4, "y": 0.1},
        {"name": "purple_block", "x": 0.5, "y": 0.2, "z": 0.6},
    ]
    path = write_scenario(tmp_path, objects)
    with pytest.raises(
        ScenarioError, match=r"^drop\.json: objects\[1\]\.z: purple_block starts inside"
    ):
        World.create(path, config=FAST)


def test_a_custom_spawner_builds_the_objects() -> None:
    spawned: list[str] = []

    def box_spawner(client_id: int, name: str, pose: Pose) -> int:
        spawned.append(name)
        shape = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=[0.02] * 3, physicsClientId=client_id
        )
        return p.createMultiBody(
            0.1, shape, -1, pose.position, pose.quaternion, physicsClientId=client_id
        )

    scenario = load_scenario(DEFAULT_SCENARIO)
    with World.create(scenario, config=FAST, spawner=box_spawner) as world:
        assert spawned == list(scenario.object_names)
        low, high = body_aabb(world.client_id, world.bodies["coin"])
        assert low[2] == pytest.approx(layout.TABLE_TOP_Z_M + 0.001, abs=1e-4)
        assert high[2] - low[2] == pytest.approx(0.04, abs=1e-3)


def test_bad_configs_are_rejected() -> None:
    with pytest.raises(ValueError, match="pose_jitter_m"):
        WorldConfig(pose_jitter_m=-0.1)
    with pytest.raises(ValueError, match="settle_s"):
        WorldConfig(settle_s=-1.0)


def test_gui_without_a_display_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    # PyBullet's GUI client ends the whole process when there is no X server.
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ScenarioError, match=r"--gui: no display \(DISPLAY is not set\)"):
        World.create(DEFAULT_SCENARIO, gui=True)


GUI_SCRIPT = """
from toolsmith.worlds.scenario import DEFAULT_SCENARIO
from toolsmith.worlds.world import World
import pybullet as p
with World.create(DEFAULT_SCENARIO, gui=True) as world:
    assert p.getConnectionInfo(world.client_id)["connectionMethod"] == p.GUI
    world.step(10)
    frame = world.camera.capture()
    print("GUI-OK", frame.depth.shape)
"""


def test_the_gui_opens_on_a_virtual_display() -> None:
    xvfb = shutil.which("xvfb-run")
    if xvfb is None:
        pytest.skip("xvfb-run is absent (make installs the xvfb package)")
    done = subprocess.run(
        [xvfb, "-a", sys.executable, "-c", GUI_SCRIPT],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=Path(__file__).resolve().parents[2],
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "GUI-OK" in done.stdout
