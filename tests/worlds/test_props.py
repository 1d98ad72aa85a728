"""Physics tests of the six task props: at rest each check fails; a good tool's motion passes."""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np
import pybullet as p
import pybullet_data
import pytest

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.props import (
    PROP_KINDS,
    TOOL_PROPS,
    NailParams,
    NailProp,
    PaneProp,
    PanProp,
    PotProp,
    PropCheck,
    RakeZoneProp,
    ScrewProp,
    spawn_props,
)
from toolsmith.worlds.props.pot import open_box_parts
from toolsmith.worlds.props.shapes import Part, body_positions, box, create_body

HZ = 240
Waypoint = tuple[Sequence[float], Sequence[float]]


@pytest.fixture
def client() -> Iterator[int]:
    client_id = p.connect(p.DIRECT)
    p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client_id)
    p.loadURDF("plane.urdf", physicsClientId=client_id)
    p.setGravity(0, 0, -9.81, physicsClientId=client_id)
    p.setTimeStep(1.0 / HZ, physicsClientId=client_id)
    yield client_id
    p.disconnect(client_id)


def simulate(client_id: int, seconds: float) -> None:
    for _ in range(int(seconds * HZ)):
        p.stepSimulation(physicsClientId=client_id)


def tool(
    client_id: int,
    parts: Sequence[Part],
    position: Sequence[float],
    mass_kg: float,
    quaternion: Sequence[float] = (0, 0, 0, 1),
) -> int:
    x, y, z = (float(v) for v in position)
    qx, qy, qz, qw = (float(v) for v in quaternion)
    pose = Pose((x, y, z), (qx, qy, qz, qw))
    return create_body(client_id, parts, pose, mass_kg, (0.9, 0.9, 0.9, 1.0), friction=0.5)


def grasp(client_id: int, body_id: int) -> int:
    """Hold ``body_id`` rigidly where it is, as the robot's grasp will."""
    position, quaternion = p.getBasePositionAndOrientation(body_id, physicsClientId=client_id)
    return p.createConstraint(
        body_id,
        -1,
        -1,
        -1,
        p.JOINT_FIXED,
        [0, 0, 0],
        [0, 0, 0],
        position,
        childFrameOrientation=quaternion,
        physicsClientId=client_id,
    )


def follow(
    client_id: int,
    constraint_id: int,
    waypoints: Sequence[Waypoint],
    seconds: float,
    max_force: float = 200.0,
) -> None:
    """Drive the grasped body through the waypoints, equal time per segment, one step each."""
    steps = max(1, int(seconds * HZ))
    segments = len(waypoints) - 1
    for i in range(1, steps + 1):
        s = i / steps * segments
        k = min(int(s), segments - 1)
        t = s - k
        p0, q0 = (np.asarray(v, dtype=float) for v in waypoints[k])
        p1, q1 = (np.asarray(v, dtype=float) for v in waypoints[k + 1])
        q1 = -q1 if np.dot(q0, q1) < 0 else q1
        q = q0 + (q1 - q0) * t
        p.changeConstraint(
            constraint_id,
            (p0 + (p1 - p0) * t).tolist(),
            jointChildFrameOrientation=(q / np.linalg.norm(q)).tolist(),
            maxForce=max_force,
            physicsClientId=client_id,
        )
        p.stepSimulation(physicsClientId=client_id)


def yaw_q(angle: float) -> list[float]:
    return list(p.getQuaternionFromEuler([0.0, 0.0, angle]))


def pitch_q(angle: float) -> list[float]:
    return list(p.getQuaternionFromEuler([0.0, angle, 0.0]))


DEFAULT_SPECS = {
    "nail": {"kind": "nail", "pose": {"position": [0.1, 0.2, 0.0], "yaw": 0.3}},
    "screw": {"kind": "screw", "pose": {"position": [0.1, 0.2, 0.0], "yaw": 0.3}},
    "pan": {"kind": "pan", "pose": {"position": [0.0, 0.0, 0.0]}},
    "pot": {"kind": "pot", "pose": {"position": [0.0, 0.0, 0.0]}},
    "rake_zone": {"kind": "rake_zone", "pose": {"position": [0.0, 0.0, 0.0]}},
    "pane": {"kind": "pane", "pose": {"position": [0.0, 0.0, 0.0]}},
}
AT_REST = {
    "nail": ("nail_depth_mm", 0.0, 0.1),
    "screw": ("screw_turn_deg", 0.0, 0.5),
    "pan": ("pancake_normal_z", 1.0, 1e-3),
    "pot": ("spheres_in_bowl", 0.0, 0.0),
    "rake_zone": ("items_in_zone", 0.0, 0.0),
    "pane": ("dirt_wiped_fraction", 0.0, 0.0),
}


@pytest.mark.parametrize("kind", sorted(PROP_KINDS))
def test_check_fails_at_rest(client: int, kind: str) -> None:
    (prop,) = spawn_props(client, [DEFAULT_SPECS[kind]], seed=3)
    simulate(client, 1.0)
    result = prop.check()
    name, expected, tolerance = AT_REST[kind]
    assert not result.success
    assert result.measured[name] == pytest.approx(expected, abs=tolerance)
    assert result.threshold


def test_registry_covers_every_tool() -> None:
    assert set(TOOL_PROPS.values()) == set(PROP_KINDS)
    assert all(PROP_KINDS[k].kind == k for k in PROP_KINDS)


# --- hammer: nail -----------------------------------------------------------------------------


@pytest.mark.parametrize(("mass_kg", "passes"), [(0.4, True), (0.02, False)])
def test_nail_driven_by_heavy_head_not_by_foam(client: int, mass_kg: float, passes: bool) -> None:
    nail = NailProp(client, Pose.from_xyz_yaw(0.1, 0.2, 0.0, 0.3))
    x, y, z = nail.target_position()
    head = tool(client, [box((0.02, 0.02, 0.02))], (x, y, z + 0.0205), mass_kg)
    p.resetBaseVelocity(head, [0, 0, -1.5], physicsClientId=client)
    simulate(client, 1.0)
    result = nail.check()
    assert result.success is passes
    depth = result.measured["nail_depth_mm"]
    assert (depth > 10.0) if passes else (depth < 1.0)


def test_nail_resting_weight_does_not_drive(client: int) -> None:
    nail = NailProp(client, Pose.from_xyz_yaw(0.0, 0.0, 0.0), NailParams(resistance_n=30.0))
    x, y, z = nail.target_position()
    tool(client, [box((0.02, 0.02, 0.02))], (x, y, z + 0.0201), 1.0)  # 9.8 N < 30 N
    simulate(client, 1.0)
    assert nail.measure()["nail_depth_mm"] < 0.5


# --- screwdriver: screw -----------------------------------------------------------------------


def test_screw_turned_by_blade_in_slot(client: int) -> None:
    screw = ScrewProp(client, Pose.from_xyz_yaw(0.1, 0.2, 0.0, 0.3))
    x, y, z = screw.target_position()
    yaw = screw.slot_yaw()
    blade = tool(client, [box((0.012, 0.0012, 0.006))], (x, y, z + 0.001), 0.1, yaw_q(yaw))
    cid = grasp(client, blade)
    here = (x, y, z + 0.001)
    follow(
        client, cid, [(here, yaw_q(yaw)), (here, yaw_q(yaw + 1.2)), (here, yaw_q(yaw + 2.4))], 1.0
    )
    result = screw.check()
    assert result.success
    assert result.measured["screw_turn_deg"] > 110.0


def test_screw_not_turned_by_flat_plate_rubbing_on_top(client: int) -> None:
    screw = ScrewProp(client, Pose.from_xyz_yaw(0.1, 0.2, 0.0, 0.3))
    x, y, z = screw.target_position()
    top = z + 0.002  # the ridges' top face
    plate = tool(client, [box((0.02, 0.02, 0.003))], (x, y, top + 0.003), 0.1)
    cid = grasp(client, plate)
    pressed = (x, y, top + 0.002)  # 1 mm into the ridges: presses with max_force
    follow(
        client,
        cid,
        [(pressed, yaw_q(0)), (pressed, yaw_q(1.2)), (pressed, yaw_q(2.4))],
        1.0,
        max_force=20.0,
    )
    result = screw.check()
    assert not result.success
    assert result.measured["screw_turn_deg"] < 5.0


# --- spatula: pan -----------------------------------------------------------------------------


def test_pancake_flipped_by_thin_plate(client: int) -> None:
    pan = PanProp(client, Pose.from_xyz_yaw(0.0, 0.0, 0.0))
    pitch, half_x, half_z = math.radians(8), 0.05, 0.001
    z0 = 0.008 + half_z * math.cos(pitch) + half_x * math.sin(pitch) + 0.0003
    x0 = -0.095
    plate = tool(client, [box((half_x, 0.04, half_z))], (x0, 0, z0), 0.1, pitch_q(pitch))
    cid = grasp(client, plate)
    # Slide under the disc, pinning it against the far wall, then lift and level.
    follow(client, cid, [((x0, 0, z0), pitch_q(pitch)), ((0.06, 0, z0), pitch_q(pitch))], 1.0)
    follow(client, cid, [((0.06, 0, z0), pitch_q(pitch)), ((0.04, 0, z0 + 0.06), pitch_q(0))], 0.5)
    assert pan.measure()["pancake_in_pan"] == 0.0  # up on the plate, above the rim
    # Turn the plate over about the disc's centre, then pull it away.
    pivot = np.asarray(pan.target_position())
    start = np.asarray(p.getBasePositionAndOrientation(plate, physicsClientId=client)[0])
    waypoints: list[Waypoint] = []
    for k in range(13):
        q = pitch_q(-math.pi * k / 12)
        rotation = np.asarray(p.getMatrixFromQuaternion(q)).reshape(3, 3)
        waypoints.append(((pivot + rotation @ (start - pivot)).tolist(), q))
    follow(client, cid, waypoints, 0.3)
    end, q_end = waypoints[-1]
    follow(client, cid, [(end, q_end), ((end[0] - 0.15, end[1], end[2] + 0.05), q_end)], 0.3)
    simulate(client, 0.5)
    result = pan.check()
    assert result.success
    assert result.measured["pancake_normal_z"] < -0.9
    assert result.measured["pancake_in_pan"] == 1.0


# --- ladle: pot -------------------------------------------------------------------------------


def scoop(client_id: int, parts: Sequence[Part], depth_m: float, half_m: float) -> None:
    """Sweep a tool with its opening facing -x along the pot floor, lift it, pour over the bowl."""
    z = 0.008 + half_m + 0.001
    x0, x1 = 0.076, -0.08 + depth_m + 0.003
    body = tool(client_id, parts, (x0, 0, z), 0.1, pitch_q(-math.pi / 2))
    cid = grasp(client_id, body)
    side = pitch_q(-math.pi / 2)
    follow(client_id, cid, [((x0, 0, z), side), ((x1, 0, z), side)], 1.2)
    up = [
        ((x1, 0, z), side),
        ((x1 + 0.005, 0, z + 0.01), pitch_q(-math.pi / 4)),
        ((0, 0, 0.03), pitch_q(0)),
        ((0, 0, 0.12), pitch_q(0)),
        ((0.3, 0, 0.12), pitch_q(0)),
    ]
    follow(client_id, cid, up, 2.0)
    follow(client_id, cid, [up[-1], ((0.3, 0, 0.12), pitch_q(2.0))], 0.6)
    simulate(client_id, 0.5)


@pytest.mark.parametrize(("moved", "passes"), [(2, True), (1, False)])
def test_pot_counts_spheres_set_in_the_bowl(client: int, moved: int, passes: bool) -> None:
    """Two spheres in the bowl pass the default check (N = 2 of 12), one sphere does not."""
    pot = PotProp(client, Pose.from_xyz_yaw(0.1, -0.2, 0.0, 0.4), rng=np.random.default_rng(2))
    bx, by, bz = pot.bowl_position()
    floor = bz - pot.params.bowl_height_m + pot.params.sphere_radius_m + 0.002
    for k, body in enumerate(pot.sphere_ids[:moved]):
        p.resetBasePositionAndOrientation(
            body, [bx + 0.03 * k, by, floor], [0, 0, 0, 1], physicsClientId=client
        )
    simulate(client, 0.5)
    result = pot.check()
    assert result.measured["spheres_in_bowl"] == moved
    assert result.success is passes
    assert result.threshold == "spheres_in_bowl >= 2"
    assert pot.judge(result.measured) == result
    other = 1.0 if passes else 2.0  # the count on the threshold's other side
    assert pot.judge({"spheres_in_bowl": other}).success is not passes


@pytest.mark.parametrize(("shape", "passes"), [("cup", True), ("flat", False)])
def test_spheres_carried_by_cup_not_by_flat_plate(client: int, shape: str, passes: bool) -> None:
    pot = PotProp(client, Pose.from_xyz_yaw(0.0, 0.0, 0.0), rng=np.random.default_rng(0))
    half = 0.035 + 0.003
    if shape == "cup":
        scoop(client, open_box_parts(0.035, 0.045, 0.003), 0.048, half)
    else:
        scoop(client, [box((half, half, 0.0015), (0, 0, 0.0015))], 0.003, half)
    result = pot.check()
    assert result.success is passes
    count = result.measured["spheres_in_bowl"]
    assert (count >= 4) if passes else (count <= 1)


# --- rake: rake_zone --------------------------------------------------------------------------


def rake_parts(kind: str) -> list[Part]:
    if kind == "comb":  # a spine with 17 teeth 2 cm apart: gaps narrower than an item
        teeth = [box((0.003, 0.003, 0.0125), (0, -0.16 + 0.02 * k, 0.0125)) for k in range(17)]
        return [box((0.005, 0.16, 0.005), (0, 0, 0.03)), *teeth]
    return [box((0.1, 0.005, 0.005), (0.1, 0, 0.005))]  # a thin stick along the pull


@pytest.mark.parametrize(("kind", "passes"), [("comb", True), ("stick", False)])
def test_items_raked_by_comb_not_by_stick(client: int, kind: str, passes: bool) -> None:
    prop = RakeZoneProp(client, Pose.from_xyz_yaw(0.0, 0.0, 0.0), rng=np.random.default_rng(1))
    z = 0.002 if kind == "comb" else 0.001
    x0, x1 = prop.target_position()[0] + 0.02, prop.zone_centre()[0] + 0.035
    body = tool(client, rake_parts(kind), (x0, 0, z), 0.15)
    cid = grasp(client, body)
    follow(
        client,
        cid,
        [((x0, 0, z), yaw_q(0)), ((x1, 0, z), yaw_q(0)), ((x1, 0, z + 0.1), yaw_q(0))],
        2.0,
    )
    simulate(client, 0.25)
    result = prop.check()
    assert result.success is passes
    count = result.measured["items_in_zone"]
    assert (count == 6) if passes else (count <= 1)


# --- squeegee: pane ---------------------------------------------------------------------------


@pytest.mark.parametrize(("half_width_m", "passes"), [(0.17, True), (0.01, False)])
def test_dirt_wiped_by_wide_blade_not_by_narrow_one(
    client: int, half_width_m: float, passes: bool
) -> None:
    pane = PaneProp(client, Pose.from_xyz_yaw(0.0, 0.0, 0.0), rng=np.random.default_rng(0))
    x, _, z_top = pane.target_position()
    x0, z = x - 0.02, z_top + 0.0003
    blade = tool(client, [box((0.005, half_width_m, 0.02), (0, 0, 0.02))], (x0, 0, z), 0.2)
    cid = grasp(client, blade)
    x1 = -x0 + 0.03
    follow(
        client,
        cid,
        [((x0, 0, z), yaw_q(0)), ((x1, 0, z), yaw_q(0)), ((x1, 0, z + 0.1), yaw_q(0))],
        1.5,
    )
    simulate(client, 0.25)
    result = pane.check()
    assert result.success is passes
    fraction = result.measured["dirt_wiped_fraction"]
    assert (fraction > 0.9) if passes else (fraction < 0.2)


# --- spawn_props and validation ---------------------------------------------------------------


def test_spawn_is_seeded(client: int) -> None:
    specs = [DEFAULT_SPECS["pot"], DEFAULT_SPECS["rake_zone"], DEFAULT_SPECS["pane"]]

    def layout(seed: int) -> list[np.ndarray]:
        pot, rake, pane = spawn_props(client, specs, seed=seed)
        assert isinstance(pot, PotProp) and isinstance(rake, RakeZoneProp)
        assert isinstance(pane, PaneProp)
        ids = [pot.sphere_ids, rake.item_ids, pane.particle_ids]
        positions = [body_positions(client, i) for i in ids]
        for prop in (pot, rake, pane):
            prop.remove()
        return positions

    first, again, other = layout(7), layout(7), layout(8)
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    assert not any(np.allclose(a, b) for a, b in zip(first, other, strict=True))


def test_spawn_applies_overrides_and_yaw(client: int) -> None:
    spec = {"kind": "nail", "pose": {"position": [0.3, 0, 0], "yaw": 1.0}, "resistance_n": 50}
    (nail,) = spawn_props(client, [spec], seed=0)
    assert isinstance(nail, NailProp)
    assert nail.params.resistance_n == 50
    assert nail.pose.quaternion == pytest.approx((0, 0, math.sin(0.5), math.cos(0.5)))


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (
            {"kind": "anvil", "pose": {"position": [0, 0, 0]}},
            r"cooking\.json: props\[0\]\.kind: unknown prop kind 'anvil' \(known: nail, pan, pane, "
            r"pot, rake_zone, screw\)",
        ),
        ({"pose": {"position": [0, 0, 0]}}, r"props\[0\]\.kind: expected a string"),
        ({"kind": "nail"}, r"props\[0\]\.pose: expected an object"),
        ({"kind": "nail", "pose": {"position": [0, 0]}}, r"props\[0\]\.pose\.position: expected 3"),
        ({"kind": "nail", "pose": {"position": [0, 0, "a"]}}, r"pose\.position: expected a finite"),
        ({"kind": "nail", "pose": {"position": [0, 0, 0], "yaw": True}}, r"pose\.yaw: expected"),
        ({"kind": "nail", "pose": {"position": [0, 0, 0], "roll": 1}}, r"pose: unknown keys"),
        (
            {"kind": "nail", "pose": {"position": [0, 0, 0]}, "hardness": 3},
            r"props\[0\]: unknown parameter 'hardness' \(known: block_height_m, .*resistance_n",
        ),
        (
            {"kind": "nail", "pose": {"position": [0, 0, 0]}, "resistance_n": -1},
            r"props\[0\]\.resistance_n: expected a positive number, got -1",
        ),
        (
            {"kind": "pot", "pose": {"position": [0, 0, 0]}, "sphere_count": 2.5},
            r"props\[0\]\.sphere_count: expected an integer",
        ),
        (
            {"kind": "pot", "pose": {"position": [0, 0, 0]}, "min_spheres": 20},
            r"props\[0\]\.min_spheres: 20 is more than sphere_count 12",
        ),
        (
            {"kind": "nail", "pose": {"position": [0, 0, 0]}, "depth_threshold_mm": 25},
            r"props\[0\]\.depth_threshold_mm: 25 mm is not below the protrusion 20 mm",
        ),
        (
            {"kind": "pane", "pose": {"position": [0, 0, 0]}, "tilt_deg": 30},
            r"props\[0\]\.tilt_deg: expected at most 5",
        ),
    ],
)
def test_spawn_errors_name_the_field(client: int, spec: dict[str, object], message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        spawn_props(client, [spec], seed=0, source="cooking.json: props")


def test_prop_check_is_validated() -> None:
    with pytest.raises(ScenarioError, match="measured: non-finite"):
        PropCheck(True, {"x": math.nan}, "x >= 1")
    with pytest.raises(ScenarioError, match="success: expected a bool"):
        PropCheck(np.bool_(True), {"x": 1.0}, "x >= 1")  # type: ignore[arg-type]


def test_tilted_pane_keeps_its_dirt(client: int) -> None:
    spec = {"kind": "pane", "pose": {"position": [0, 0, 0]}, "tilt_deg": 5}
    (pane,) = spawn_props(client, [spec], seed=2)
    simulate(client, 1.0)
    assert pane.measure()["dirt_wiped_fraction"] == 0.0
