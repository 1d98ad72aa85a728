"""Skills aimed at perception's estimates: within the grasp's tolerance they work, beyond it they
fail cleanly with what went wrong (the simulator's truth only scores the outcome)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray
from skill_worlds import skill_world

from toolsmith.manipulation.errors import ManipulationError
from toolsmith.manipulation.skills import JoinSkill, SkillContext, run_skill
from toolsmith.manipulation.skills.estimate import ObjectEstimate
from toolsmith.manipulation.skills.geometry import body_pose
from toolsmith.manipulation.skills.results import SkillFailed, SkillResult
from toolsmith.worlds.parts import local_aabb


def _turn(degrees: float) -> NDArray[np.float64]:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def offset_estimate(
    ctx: SkillContext, name: str, across_m: float, degrees: float
) -> ObjectEstimate:
    """The estimate of ``name`` moved ``across_m`` across its long axis and turned ``degrees``.

    Its seen points are the top of its box where the estimate puts it.
    """
    position, rotation = body_pose(ctx.client_id, ctx.body(name))
    spec = ctx.spec(name)
    axis = rotation[:, int(np.argmax(spec.dimensions_m))]
    across = np.cross((0.0, 0.0, 1.0), axis)
    moved = position + across_m * across / np.linalg.norm(across)
    turned = _turn(degrees) @ rotation
    low, high = local_aabb(spec.parts)
    grid = np.stack(np.meshgrid(np.linspace(low[0], high[0], 15),
                                np.linspace(low[1], high[1], 15)), -1).reshape(-1, 2)  # fmt: skip
    top = np.column_stack([grid, np.full(len(grid), high[2])])
    return ObjectEstimate(moved, turned, top @ turned.T + moved)


def _joined(
    scenario: str, part: str, handle: str, aimed: str, across_m: float, degrees: float
) -> SkillResult:
    with skill_world(scenario) as (_, ctx):
        ctx.estimates[aimed] = offset_estimate(ctx, aimed, across_m, degrees)
        return run_skill(JoinSkill(ctx, part, handle))


@pytest.mark.parametrize(
    ("scenario", "part", "handle", "aimed", "across_m", "degrees", "fails_with"),
    [
        ("woodworking-hit-nail", "metal_square", "wood_long_endPoint", "metal_square", 0.005, 5,
         None),
        ("woodworking-hit-nail", "metal_square", "wood_long_endPoint", "metal_square", 0.02, 0,
         "magnets 20.0 mm apart"),
        ("woodworking-hit-nail", "metal_square", "wood_long_endPoint", "wood_long_endPoint",
         0.005, 5, None),
        ("woodworking-hit-nail", "metal_square", "wood_long_endPoint", "wood_long_endPoint",
         0.08, 0, "no grip on wood_long_endPoint"),
    ],
)  # fmt: skip
def test_a_magnetic_join_aimed_at_an_estimate(
    scenario: str, part: str, handle: str, aimed: str, across_m: float, degrees: float,
    fails_with: str | None,
) -> None:  # fmt: skip
    joined = _joined(scenario, part, handle, aimed, across_m, degrees)
    if fails_with is None:
        assert joined.success, joined.reason
    else:
        assert not joined.success and fails_with in joined.reason


@pytest.mark.slow
@pytest.mark.parametrize(
    ("scenario", "part", "handle", "across_m", "fails_with"),
    [
        ("woodworking-hit-nail", "yellow_foam", "screwdriver_small", 0.01, None),
        ("woodworking-hit-nail", "yellow_foam", "screwdriver_small", 0.08, "the tip missed"),
        ("woodworking-screw-slot", "coin", "pliers", 0.01, None),
        ("woodworking-screw-slot", "coin", "pliers", 0.04, "the jaws missed coin"),
    ],
)
def test_a_pierce_and_a_clamp_aimed_at_an_offset_part(
    scenario: str, part: str, handle: str, across_m: float, fails_with: str | None
) -> None:
    joined = _joined(scenario, part, handle, part, across_m, 0.0)
    if fails_with is None:
        assert joined.success, joined.reason
    else:
        assert not joined.success and fails_with in joined.reason


def test_the_context_aims_at_the_estimate_when_it_has_one_and_at_the_truth_otherwise() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        truth = body_pose(ctx.client_id, ctx.body("metal_square"))
        assert np.allclose(ctx.frame_of("metal_square")[0], truth[0])
        estimate = offset_estimate(ctx, "metal_square", 0.03, 10.0)
        ctx.estimates["metal_square"] = estimate
        assert np.allclose(ctx.frame_of("metal_square")[0], estimate.position_m)
        assert np.allclose(ctx.frame_of("metal_square")[1], estimate.rotation)
        assert ctx.top_z_of("metal_square") == pytest.approx(estimate.top_z_m)
        beside = estimate.position_m + np.array([0.5, 0.0, 0.0])
        assert np.allclose(ctx.surface_above("metal_square", beside), beside)
        above = ctx.surface_above("metal_square", estimate.position_m)
        assert above[2] == pytest.approx(estimate.top_z_m)


def test_without_an_estimate_the_executives_context_fails_instead_of_aiming_at_the_truth() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        ctx.aim_at_truth = False
        with pytest.raises(SkillFailed, match=r"metal_square is not perceived \(no estimate\)"):
            ctx.frame_of("metal_square")
        ctx.unseen["metal_square"] = "not in the latest camera frame"
        with pytest.raises(SkillFailed, match="not in the latest camera frame"):
            ctx.top_z_of("metal_square")
        ctx.estimates["metal_square"] = offset_estimate(ctx, "metal_square", 0.0, 0.0)
        ctx.unseen.clear()
        assert np.allclose(
            ctx.frame_of("metal_square")[0], ctx.estimates["metal_square"].position_m
        )


def test_a_join_on_an_unperceived_part_fails_cleanly_before_it_moves() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        ctx.aim_at_truth = False
        ctx.estimates["wood_long_endPoint"] = offset_estimate(ctx, "wood_long_endPoint", 0.0, 0.0)
        result = run_skill(JoinSkill(ctx, "metal_square", "wood_long_endPoint"))
        assert not result.success
        assert "metal_square is not perceived" in result.reason


def test_an_estimate_checks_its_fields() -> None:
    points = np.zeros((1, 3))
    with pytest.raises(ManipulationError, match="rotation"):
        ObjectEstimate(np.zeros(3), np.ones((3, 3)), points)
    with pytest.raises(ManipulationError, match="points_world"):
        ObjectEstimate(np.zeros(3), np.eye(3), np.zeros((0, 3)))
    with pytest.raises(ManipulationError, match="position_m"):
        ObjectEstimate(np.zeros(2), np.eye(3), points)
