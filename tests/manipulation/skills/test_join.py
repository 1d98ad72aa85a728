"""The join skill in DIRECT worlds: each attachment kind holds or fails with a reason; cancel."""

from __future__ import annotations

from collections.abc import Generator
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
from skill_worlds import skill_world

from toolsmith.manipulation.errors import ManipulationError
from toolsmith.manipulation.skills import (
    CancelToken,
    JoinSkill,
    ReleaseSkill,
    SkillContext,
    UseSkill,
    run_skill,
)
from toolsmith.manipulation.skills.base import SkillBase
from toolsmith.manipulation.skills.context import TIME_STEP_S
from toolsmith.manipulation.skills.hold import grip_point, grip_points, varied
from toolsmith.manipulation.skills.release import object_poses
from toolsmith.manipulation.skills.results import SkillResult
from toolsmith.worlds.catalogue import load_catalogue
from toolsmith.worlds.parts import local_aabb
from toolsmith.worlds.scenario import load_scenario

FLIP_01 = Path(__file__).parents[1] / "data" / "paper-sim-flip-01-v1.json"
"""paper-sim-flip-01 as first built (the suite has since drawn it again)."""

FASTEN_01 = Path(__file__).parents[1] / "data" / "adapt-sim-fasten-01-v2.json"
"""adapt-sim-fasten-01: after a failed clamp the pliers come back beside the gripper sleeve."""


def _position(ctx: SkillContext, name: str) -> tuple[float, float, float]:
    """World position (m) of the object ``name``."""
    position = p.getBasePositionAndOrientation(ctx.body(name), physicsClientId=ctx.client_id)[0]
    return (position[0], position[1], position[2])


def _gap(ctx: SkillContext) -> float:
    """Distance (m) between the held tool's handle and part origins."""
    held = ctx.held
    assert held is not None and held.join is not None
    a = p.getBasePositionAndOrientation(held.handle_id, physicsClientId=ctx.client_id)[0]
    b = p.getBasePositionAndOrientation(held.join.part_id, physicsClientId=ctx.client_id)[0]
    return float(np.linalg.norm(np.subtract(a, b)))


def test_magnetic_join_holds_through_a_hammer_blow() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        joined = run_skill(JoinSkill(ctx, "metal_square", "wood_long_endPoint"))
        assert joined.success, joined.reason
        assert joined.tool is ctx.held and joined.tool is not None
        assert joined.tool.join is not None and joined.tool.join.kind == "magnetic"
        assert joined.measured["strength_n"] == 40.0
        assert joined.measured["magnet_gap_mm"] <= 10.0
        before = _gap(ctx)
        used = run_skill(UseSkill(ctx, joined.tool, "hit"))
        assert used.success, used.reason
        assert joined.tool.broken is None
        assert used.measured["join_peak_load_n"] < 40.0
        assert _gap(ctx) == pytest.approx(before, abs=0.002)


def test_pierce_join_holds_a_foam_head_through_the_swing() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        joined = run_skill(JoinSkill(ctx, "yellow_foam", "screwdriver_small"))
        assert joined.success, joined.reason
        assert joined.tool is not None and joined.tool.join is not None
        assert joined.tool.join.kind == "pierce"
        assert joined.measured["pierce_depth_mm"] == pytest.approx(12.0)
        before = _gap(ctx)
        run_skill(UseSkill(ctx, joined.tool, "hit"))
        assert joined.tool.broken is None
        assert _gap(ctx) == pytest.approx(before, abs=0.002)


def test_grasp_join_holds_a_coin_through_the_twist() -> None:
    with skill_world("woodworking-screw-slot") as (_, ctx):
        joined = run_skill(JoinSkill(ctx, "coin", "pliers"))
        assert joined.success, joined.reason
        assert joined.tool is not None and joined.tool.join is not None
        assert joined.tool.join.kind == "grasp"
        assert joined.measured["thickness_mm"] == pytest.approx(2.0)
        before = _gap(ctx)
        used = run_skill(UseSkill(ctx, joined.tool, "screw"))
        assert used.success, used.reason
        assert joined.tool.broken is None
        assert _gap(ctx) == pytest.approx(before, abs=0.003)


def test_magnetic_join_needs_magnets_on_both() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        result = run_skill(JoinSkill(ctx, "yellow_foam", "wood_long_endPoint"))
        assert not result.success
        assert result.reason == "no magnet on yellow_foam"
        assert ctx.held is None  # the pair was rejected before the arm moved
        assert result.sim_time_s == 0.0


def test_tip_does_not_pierce_metal() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        result = run_skill(JoinSkill(ctx, "metal_square", "screwdriver_small"))
        assert not result.success
        assert result.reason.startswith("tip does not pierce metal")
        assert result.measured["press_force_n"] > 1.0  # the tip pressed on the plate
        assert ctx.held is not None and ctx.held.join is None  # still holding the screwdriver


def test_part_too_thick_for_the_jaws() -> None:
    with skill_world("woodworking-screw-slot") as (_, ctx):
        result = run_skill(JoinSkill(ctx, "tuna_can", "pliers"))
        assert not result.success
        assert result.reason == "part does not fit the jaws (thickness 40.0 mm > jaw 20.0 mm)"
        assert result.measured["thickness_mm"] == pytest.approx(40.0)


def test_join_rejects_bad_names() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        with pytest.raises(ManipulationError, match=r"unknown object 'anvil' \(known: beans_tin"):
            JoinSkill(ctx, "anvil", "wood_long_endPoint")
        with pytest.raises(ManipulationError, match="both 'metal_square'"):
            JoinSkill(ctx, "metal_square", "metal_square")


class _Hold(SkillBase):
    """Hold the tool still for a while (the join is checked every step)."""

    def _body(self) -> Generator[None, None, SkillResult]:
        yield from self.wait(1.0)
        held = self.ctx.held
        assert held is not None
        return self._outcome(held.broken is None, held.broken or "held")


def test_joins_come_apart_under_too_much_load() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        joined = run_skill(JoinSkill(ctx, "metal_square", "wood_long_endPoint"))
        assert joined.success, joined.reason
        held = joined.tool
        assert held is not None and held.part_id is not None
        part = held.part_id
        z0 = p.getBasePositionAndOrientation(part, physicsClientId=ctx.client_id)[0][2]
        held.set_hand_force(200.0)  # a grip stronger than the magnets: the join gives way first
        p.changeDynamics(part, -1, mass=6.0, physicsClientId=ctx.client_id)  # 59 N > 40 N
        result: SkillResult = run_skill(_Hold(ctx))
        assert not result.success
        assert result.reason.startswith("came apart: magnetic join of metal_square")
        z1 = p.getBasePositionAndOrientation(part, physicsClientId=ctx.client_id)[0][2]
        assert z1 < z0 - 0.05  # it fell


def test_cancel_mid_join_stops_the_arm_smoothly() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        speeds: list[np.ndarray] = []
        result = run_skill(
            JoinSkill(ctx, "metal_square", "wood_long_endPoint"),
            CancelToken(after_sim_s=0.5),
            on_step=lambda _: speeds.append(ctx.arm.joint_velocities()),
        )
        assert result.cancelled and not result.success
        assert result.reason == "cancelled while approaching wood_long_endPoint"
        velocities = np.array(speeds)
        cancel_step = round(0.5 / TIME_STEP_S)
        assert np.abs(velocities[cancel_step]).max() > 0.5  # it was moving fast
        assert np.abs(velocities[-1]).max() < 0.02  # and came to rest
        accelerations = np.abs(np.diff(velocities[cancel_step:], axis=0)) / TIME_STEP_S
        assert np.all(accelerations.max(axis=0) <= 1.05 * ctx.arm.acceleration_limits)
        assert result.sim_time_s < 0.5 + 0.6  # the ruckig stop is short


def test_a_square_plate_is_clamped_the_same_way_up_after_a_failed_join() -> None:
    """The tongs can clamp a square plate rolled either way up at all but the same turn; the
    roll must not depend on how the world settled. In paper-sim-flip-01 a failed magnet join
    before it once rolled the tongs the other way, and the flip that verification had seen
    work failed."""
    clamped = []
    for after_a_failed_join in (False, True):
        with skill_world(load_scenario(FLIP_01)) as (_, ctx):
            if after_a_failed_join:
                rest = object_poses(ctx)
                failed = run_skill(JoinSkill(ctx, "metal_square", "wood_long_midPoint"))
                assert not failed.success
                assert run_skill(ReleaseSkill(ctx, rest)).success
            joined = run_skill(JoinSkill(ctx, "metal_square", "tongs"))
            assert joined.success, joined.reason
            assert joined.tool is not None
            clamped.append(joined.tool.part_in_handle())
            used = run_skill(UseSkill(ctx, joined.tool, "flip"))
            assert used.success, used.reason
    assert np.allclose(clamped[0], clamped[1], atol=0.05)


def test_a_handle_set_down_beside_a_neighbour_is_grasped_a_little_along() -> None:
    """In adapt-sim-fasten-01 the pliers slip in the hand during a failed clamp and are set
    down 8 cm from where they lay, beside the gripper sleeve: a finger descending at the first
    grasp point would touch the sleeve. The next point along the handle is taken instead, and
    the designated screwdriver is built."""
    with skill_world(load_scenario(FASTEN_01)) as (_, ctx):
        rest = object_poses(ctx)
        assert not run_skill(JoinSkill(ctx, "square_wood", "pliers")).success
        assert run_skill(ReleaseSkill(ctx, rest)).success
        moved = np.linalg.norm(np.subtract(_position(ctx, "pliers"), rest["pliers"][0]))
        assert moved > 0.05
        joined = run_skill(JoinSkill(ctx, "coin", "pliers"))
        assert joined.success, joined.reason
        assert joined.measured["regrip_points"] >= 1.0
        used = run_skill(UseSkill(ctx, joined.tool, "screw"))
        assert used.success, used.reason


def test_a_handle_in_open_space_is_grasped_at_the_first_point() -> None:
    with skill_world(load_scenario(FASTEN_01)) as (_, ctx):
        joined = run_skill(JoinSkill(ctx, "coin", "pliers"))
        assert joined.success, joined.reason
        assert "regrip_points" not in joined.measured


def test_grip_points_start_at_the_grip_point_and_stay_on_the_handle() -> None:
    spec = load_catalogue().spec("pliers")
    feature = np.array([0.08, 0.0, 0.0])
    points = grip_points(spec, feature)
    assert np.allclose(points[0], grip_point(spec, feature))
    axis = int(np.argmax(spec.dimensions_m))
    low, high = local_aabb(spec.parts_with_role("handle") or spec.parts)
    shifts = [round(float(q[axis] - points[0][axis]), 3) for q in points[1:]]
    assert shifts and set(shifts) <= {0.02, -0.02, 0.04, -0.04}
    assert all(low[axis] + 0.015 <= q[axis] <= high[axis] - 0.015 for q in points)


def _grip(variant: int) -> tuple[float, float, float, float]:
    """The hand's orientation on the handle after a magnetic join of the given variant."""
    with skill_world("woodworking-hit-nail") as (_, ctx):
        joined = run_skill(JoinSkill(ctx, "metal_square", "wood_long_endPoint", variant))
        assert joined.success, joined.reason
        assert joined.tool is not None
        x, y, z, w = joined.tool.grip_orientation
        return (x, y, z, w)


def test_a_later_variant_takes_the_handle_the_other_way_round_and_the_join_still_holds() -> None:
    usual, turned = _grip(0), _grip(1)
    # the angle between the two hand orientations on the handle: a half turn
    dot = abs(sum(a * b for a, b in zip(usual, turned, strict=True)))
    assert 2 * np.degrees(np.arccos(min(1.0, dot))) == pytest.approx(180.0, abs=15.0)


def test_variants_start_from_later_grip_points_in_turn() -> None:
    points = [np.array([float(i), 0.0, 0.0]) for i in range(3)]
    firsts = [float(varied(points, v)[0][0]) for v in range(7)]
    assert firsts == [0.0, 1.0, 2.0, 0.0, 1.0, 2.0, 0.0]
    assert sorted(float(q[0]) for q in varied(points, 5)) == [0.0, 1.0, 2.0]
    with (
        skill_world("woodworking-hit-nail") as (_, ctx),
        pytest.raises(ValueError, match="variant must be >= 0, got -1"),
    ):
        JoinSkill(ctx, "metal_square", "wood_long_endPoint", -1)
