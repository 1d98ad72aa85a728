"""The release skill in DIRECT worlds: parts set down and left behind, the arm home; cancel."""

from __future__ import annotations

from collections.abc import Generator
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
from skill_worlds import skill_world

from toolsmith.manipulation.errors import ManipulationError
from toolsmith.manipulation.skills import (
    SKILLS,
    CancelToken,
    JoinSkill,
    ReleaseSkill,
    SkillContext,
    object_poses,
    run_skill,
)
from toolsmith.manipulation.skills.base import SkillBase
from toolsmith.manipulation.skills.context import TIME_STEP_S
from toolsmith.manipulation.skills.results import SkillResult
from toolsmith.worlds.layout import TABLE_TOP_Z_M
from toolsmith.worlds.scenario import load_scenario

PART, HANDLE = "metal_square", "wood_long_endPoint"


class _Swing(SkillBase):
    """Turn the arm's base joint by ``turn_rad`` and lift the shoulder (a big hand motion)."""

    def __init__(self, ctx: SkillContext, turn_rad: float = 0.6) -> None:
        super().__init__(ctx)
        self.turn_rad = turn_rad

    def _body(self) -> Generator[None, None, SkillResult]:
        goal = self.ctx.arm.joint_positions() + np.array([self.turn_rad, -0.3, 0, 0, 0, 0, 0])
        yield from self.move_joints(goal, 0.3)
        yield from self.wait(0.5)
        return self._outcome(True, "swung")


def _position(ctx: SkillContext, name: str) -> np.ndarray:
    return np.asarray(
        p.getBasePositionAndOrientation(ctx.body(name), physicsClientId=ctx.client_id)[0]
    )


def _hand(ctx: SkillContext) -> np.ndarray:
    state = p.getLinkState(ctx.arm.body_id, ctx.arm.ee_link, physicsClientId=ctx.client_id)
    return np.asarray(state[4])


def _home_error(ctx: SkillContext) -> float:
    return float(np.max(np.abs(ctx.arm.joint_positions() - ctx.arm.home)))


def test_release_is_registered() -> None:
    assert SKILLS["release"] is ReleaseSkill


def test_detach_frees_the_part_while_the_handle_stays_in_the_hand() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        joined = run_skill(JoinSkill(ctx, PART, HANDLE))
        assert joined.success, joined.reason
        held = joined.tool
        assert held is not None and held.join is not None
        part_id = held.join.part_id
        undone = held.detach()
        assert undone is not None and undone.part_name == PART
        assert held.join is None and held.body_ids == (held.handle_id,)
        assert not any(part_id in pair[:2] for pair in held.ignored_pairs)
        assert held.detach() is None  # nothing left to undo
        part, handle, hand = _position(ctx, PART), _position(ctx, HANDLE), _hand(ctx)
        swung = run_skill(_Swing(ctx))
        assert swung.success, swung.reason
        moved = _hand(ctx) - hand
        assert np.linalg.norm(moved) > 0.15
        # the handle moved with the hand; the part stayed behind (it falls onto the table)
        assert np.linalg.norm(_position(ctx, HANDLE) - handle - moved) < 0.03
        assert np.linalg.norm((_position(ctx, PART) - part)[:2]) < 0.05
        assert ctx.held is held and not held.released


def test_release_after_a_join_puts_both_parts_back_and_goes_home() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        rest = object_poses(ctx)
        joined = run_skill(JoinSkill(ctx, PART, HANDLE))
        assert joined.success, joined.reason
        held = joined.tool
        assert held is not None
        result = run_skill(ReleaseSkill(ctx, rest))
        assert result.success, result.reason
        assert result.reason == f"set {PART} down; set {HANDLE} down; arm home"
        assert result.measured["home_error_rad"] < 0.05 and _home_error(ctx) < 0.05
        assert ctx.held is None and held.released and held.join is None
        assert not held.ignored_pairs  # every collision filter is undone
        held.release()  # a second time does nothing
        for name in (PART, HANDLE):
            assert np.linalg.norm((_position(ctx, name) - rest[name][0])[:2]) < 0.03, name
            assert _position(ctx, name)[2] < TABLE_TOP_Z_M + 0.05, name  # on the table
        before = {name: _position(ctx, name) for name in (PART, HANDLE)}
        assert run_skill(_Swing(ctx)).success
        for name in (PART, HANDLE):  # neither moves with the hand any more
            assert np.linalg.norm(_position(ctx, name) - before[name]) < 0.005, name


def test_release_without_rest_poses_puts_the_handle_back_where_it_was_taken() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        rest = object_poses(ctx)["screwdriver_small"][0]
        failed = run_skill(JoinSkill(ctx, PART, "screwdriver_small"))
        assert failed.reason.startswith("tip does not pierce metal")
        assert ctx.held is not None and ctx.held.join is None
        result = run_skill(ReleaseSkill(ctx))
        assert result.success, result.reason
        assert result.reason == "set screwdriver_small down; arm home"
        assert ctx.held is None and _home_error(ctx) < 0.05
        here = _position(ctx, "screwdriver_small")
        assert np.linalg.norm((here - rest)[:2]) < 0.03 and here[2] < TABLE_TOP_Z_M + 0.05


def test_release_with_nothing_held_is_a_result_and_goes_home() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        assert run_skill(_Swing(ctx)).success
        assert _home_error(ctx) > 0.5
        result = run_skill(ReleaseSkill(ctx, object_poses(ctx)))
        assert result.success, result.reason
        assert result.reason == "nothing in the hand; arm home"
        assert result.measured["home_error_rad"] < 0.05 and ctx.held is None


def test_release_of_a_tool_that_came_apart_puts_the_handle_back() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        rest = object_poses(ctx)
        joined = run_skill(JoinSkill(ctx, PART, HANDLE))
        held = joined.tool
        assert joined.success and held is not None and held.part_id is not None
        held.set_hand_force(200.0)  # a grip stronger than the magnets: the join gives way
        p.changeDynamics(held.part_id, -1, mass=6.0, physicsClientId=ctx.client_id)
        assert run_skill(_Swing(ctx, turn_rad=0.1)).reason.startswith("came apart")
        result = run_skill(ReleaseSkill(ctx, rest))
        assert result.success, result.reason
        assert result.reason == f"{PART} had come apart; set {HANDLE} down; arm home"
        assert ctx.held is None and not held.ignored_pairs
        assert np.linalg.norm((_position(ctx, HANDLE) - rest[HANDLE][0])[:2]) < 0.03


def test_cancel_mid_release_stops_the_arm_smoothly_and_keeps_the_tool() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        rest = object_poses(ctx)
        joined = run_skill(JoinSkill(ctx, PART, HANDLE))
        assert joined.success, joined.reason
        speeds: list[np.ndarray] = []
        result = run_skill(
            ReleaseSkill(ctx, rest),
            CancelToken(after_sim_s=0.3),
            on_step=lambda _: speeds.append(ctx.arm.joint_velocities()),
        )
        assert result.cancelled and not result.success
        assert result.reason == f"cancelled while setting down {PART}"
        velocities = np.array(speeds)
        cancel_step = round(0.3 / TIME_STEP_S)
        assert np.abs(velocities[cancel_step]).max() > 0.5  # it was moving
        assert np.abs(velocities[-1]).max() < 0.02  # and came to rest
        accelerations = np.abs(np.diff(velocities[cancel_step:], axis=0)) / TIME_STEP_S
        assert np.all(accelerations.max(axis=0) <= 1.05 * ctx.arm.acceleration_limits)
        assert result.sim_time_s < 0.3 + 0.6  # the ruckig stop is short
        held = ctx.held  # still holding the whole tool, ready for another release
        assert held is joined.tool and held is not None and held.join is not None


def test_release_rejects_bad_rest_poses() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        with pytest.raises(ManipulationError, match=r"unknown object 'anvil' \(known: "):
            ReleaseSkill(ctx, {"anvil": (np.zeros(3), np.eye(3))})
        with pytest.raises(ValueError, match=r"rest pose of 'metal_square': expected a \(3,\)"):
            ReleaseSkill(ctx, {PART: (np.zeros(2), np.eye(3))})


def test_a_handle_the_arm_cannot_set_down_in_place_is_set_down_a_little_higher() -> None:
    """In this adapt-sim scene the pliers come back from a failed clamp where the fingers would
    touch the table at the set-down pose; they are let go 2 cm above it and land flat, not
    dropped from wherever the hand stopped."""
    scene = load_scenario(Path(__file__).parents[1] / "data" / "adapt-sim-fasten-01-v2.json")
    with skill_world(scene) as (_, ctx):
        rest = object_poses(ctx)
        failed = run_skill(JoinSkill(ctx, "square_wood", "pliers"))
        assert not failed.success
        released = run_skill(ReleaseSkill(ctx, rest))
        assert released.success, released.reason
        assert released.reason.startswith("set pliers down from 2 cm higher")
        assert ctx.held is None and _home_error(ctx) <= 0.05
        assert abs(_position(ctx, "pliers")[2] - rest["pliers"][0][2]) < 0.005
        upright = p.getMatrixFromQuaternion(
            p.getBasePositionAndOrientation(ctx.body("pliers"), physicsClientId=ctx.client_id)[1]
        )
        assert np.allclose(np.reshape(upright, (3, 3))[:, 2], rest["pliers"][1][:, 2], atol=0.05)


def test_a_tool_taken_at_the_edge_of_reach_is_set_down_not_dropped() -> None:
    """In this faults-sim scene the handle lies so far out that the join ends with the hand
    32 cm above the table at 0.78 m from the base, where rising a further 3 cm is out of reach.
    The carry then crosses from the height the hand is at (already above the safe height):
    both parts are set down near where they lay, not let go of in mid-air."""
    suite = Path(__file__).parents[3] / "worlds" / "data" / "suites" / "faults-sim"
    scene = load_scenario(suite / "faults-sim-scoop-07.copy0.json")
    with skill_world(scene) as (_, ctx):
        rest = object_poses(ctx)
        joined = run_skill(JoinSkill(ctx, "steel_bowl_small", "wood_long_endPoint"))
        assert joined.success, joined.reason
        hand = _hand(ctx)
        assert np.hypot(hand[0], hand[1]) > 0.75 and hand[2] > TABLE_TOP_Z_M + 0.3
        released = run_skill(ReleaseSkill(ctx, rest))
        assert released.success, released.reason
        assert "where it was" not in released.reason, released.reason
        for name in ("steel_bowl_small", "wood_long_endPoint"):
            assert np.linalg.norm((_position(ctx, name) - rest[name][0])[:2]) < 0.03, name
            assert _position(ctx, name)[2] < TABLE_TOP_Z_M + 0.05, name
