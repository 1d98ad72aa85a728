"""The use skills aim at the props' moving parts as perceived, the truth only where allowed."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from skill_worlds import skill_world

from toolsmith.manipulation.skills import SkillContext, cooking, woodworking
from toolsmith.manipulation.skills.base import SkillFailed
from toolsmith.manipulation.skills.prop_estimate import PropEstimate
from toolsmith.worlds.props import ScrewProp

UP = np.array([0.0, 0.0, woodworking.STRIKE_HEIGHT_M])
ASIDE = np.array([0.02, 0.0, 0.0])


class _Stop(Exception):
    """Raised by the patched carry: the skill has chosen where to go first."""


@pytest.fixture(scope="module")
def nail_ctx() -> Iterator[SkillContext]:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        yield ctx


@pytest.fixture(scope="module")
def screw_ctx() -> Iterator[SkillContext]:
    with skill_world("woodworking-screw-slot") as (_, ctx):
        yield ctx


def _fake_skill(ctx: SkillContext) -> Any:
    """Just enough of a MotionSkill for a use skill to choose its first target."""
    shape = SimpleNamespace(lowest=lambda frame: np.zeros(3))
    return SimpleNamespace(
        ctx=ctx,
        phase=lambda name: None,
        shape=lambda tool: shape,
        keyframe=lambda: SimpleNamespace(yaw=0.0),
    )


def _fake_tool() -> Any:
    return SimpleNamespace(hand_frame=lambda: (np.zeros(3), np.eye(3)))


def _first_target(monkeypatch: pytest.MonkeyPatch, ctx: SkillContext) -> np.ndarray:
    """Run ``hit`` up to its first carry; return the point it carries the head over."""
    seen: list[np.ndarray] = []

    def placed(frame: object, point: object, target: np.ndarray, yaw: float) -> None:
        seen.append(np.asarray(target))

    def carry(skill: object, keyframe: object) -> Iterator[None]:
        raise _Stop
        yield

    monkeypatch.setattr(woodworking, "placed", placed)
    monkeypatch.setattr(woodworking, "carry", carry)
    with pytest.raises(_Stop):
        next(woodworking.hit(_fake_skill(ctx), _fake_tool(), ctx.prop("nail")))
    return seen[0]


def test_a_context_that_may_not_aim_at_the_truth_fails_cleanly_without_an_estimate(
    nail_ctx: SkillContext,
) -> None:
    nail = nail_ctx.prop("nail")
    with _not_at_truth(nail_ctx):
        with pytest.raises(SkillFailed, match=r"^the nail is not perceived \(no estimate\)$"):
            nail_ctx.prop_target(nail)
        nail_ctx.props_unseen["nail"] = "only 3 camera points on the nail head (needs 8)"
        with pytest.raises(SkillFailed, match=r"not perceived \(only 3 camera points"):
            nail_ctx.prop_target(nail)


@contextmanager
def _not_at_truth(ctx: SkillContext) -> Iterator[None]:
    """Aim ``ctx`` as the executive does (never at the truth); restore it, estimates cleared."""
    ctx.aim_at_truth = False
    try:
        yield
    finally:
        ctx.aim_at_truth = True
        ctx.prop_estimates.clear()
        ctx.props_unseen.clear()


def test_the_hit_aims_at_the_estimate_not_the_truth(
    nail_ctx: SkillContext, monkeypatch: pytest.MonkeyPatch
) -> None:
    nail = nail_ctx.prop("nail")
    truth = np.asarray(nail.target_position())
    assert np.allclose(_first_target(monkeypatch, nail_ctx), truth + UP)
    offset = truth + np.array([0.01, -0.02, 0.03])
    with _not_at_truth(nail_ctx):
        nail_ctx.prop_estimates["nail"] = PropEstimate("nail", offset)
        assert np.allclose(_first_target(monkeypatch, nail_ctx), offset + UP)
        nail_ctx.prop_estimates.clear()
        with pytest.raises(SkillFailed, match="the nail is not perceived"):
            _first_target(monkeypatch, nail_ctx)


def test_the_screw_turns_the_blade_along_the_estimated_slot(
    screw_ctx: SkillContext, monkeypatch: pytest.MonkeyPatch
) -> None:
    screw = screw_ctx.prop("screw")
    assert isinstance(screw, ScrewProp)
    directions: list[np.ndarray] = []

    def across(shape: object, frame: np.ndarray, direction: np.ndarray) -> np.ndarray:
        directions.append(np.asarray(direction))
        raise _Stop

    monkeypatch.setattr(woodworking, "hanging", lambda frame, shape: frame)
    monkeypatch.setattr(woodworking, "across", across)
    yaw = screw.slot_yaw() + math.radians(30.0)
    target = np.asarray(screw.target_position())
    with _not_at_truth(screw_ctx):
        screw_ctx.prop_estimates["screw"] = PropEstimate("screw", target, yaw)
        with pytest.raises(_Stop):
            next(woodworking.screw(_fake_skill(screw_ctx), _fake_tool(), screw))
    slot = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    assert np.allclose(directions[0], np.cross([0.0, 0.0, 1.0], slot))


def test_the_flip_turns_the_egg_over_where_the_blade_carried_it_when_aiming_at_estimates() -> None:
    with skill_world("cooking-flip-eggs") as (_, ctx):
        pan = ctx.prop("pan")
        truth = np.asarray(pan.target_position())
        predicted = np.array([0.1, 0.2, 0.3])
        assert np.array_equal(ctx.prop_carried(pan, predicted), truth)  # verification: truth
        ctx.prop_estimates["pan"] = PropEstimate("pan", truth + ASIDE)
        assert np.array_equal(ctx.prop_carried(pan, predicted), predicted)
        assert np.allclose(ctx.prop_target(pan), truth + ASIDE)
        slide = np.array([1.0, 0.0, 0.0])
        on_blade = cooking._on_the_blade(pan, slide)
        assert on_blade[0] > pan.pose.position[0] and on_blade[2] > truth[2] + 0.05


def test_an_estimate_is_checked() -> None:
    from toolsmith.manipulation.errors import ManipulationError

    with pytest.raises(ManipulationError, match="3 finite"):
        PropEstimate("nail", np.array([0.0, 1.0]))
    with pytest.raises(ManipulationError, match="expected a slot yaw"):
        PropEstimate("screw", np.zeros(3))
    with pytest.raises(ManipulationError, match="finite yaw on a screw"):
        PropEstimate("nail", np.zeros(3), 0.3)
