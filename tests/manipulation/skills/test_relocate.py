"""The relocate skill in DIRECT worlds: an object picked up and set down elsewhere, arm home."""

from __future__ import annotations

import numpy as np
import pytest
from skill_worlds import skill_world

from toolsmith.manipulation.errors import ManipulationError
from toolsmith.manipulation.skills.geometry import body_pose
from toolsmith.manipulation.skills.relocate import RelocateSkill
from toolsmith.manipulation.skills.results import run_skill


def test_a_stick_is_carried_to_a_free_spot_and_left_lying_as_it_was() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        body = ctx.body("wood_long_endPoint")
        before, turn = body_pose(ctx.client_id, body)
        result = run_skill(RelocateSkill(ctx, "wood_long_endPoint", (0.66, 0.40)))
        assert result.success, result.reason
        after, turn_after = body_pose(ctx.client_id, body)
        assert result.measured["off_target_m"] < 0.03
        assert result.measured["moved_m"] == pytest.approx(
            float(np.linalg.norm(after[:2] - before[:2]))
        )
        assert abs(after[2] - before[2]) < 0.01  # lying on the table again
        assert float(np.trace(turn.T @ turn_after)) > 2.9  # turned as it was (within ~15 deg)
        assert ctx.held is None
        assert np.max(np.abs(ctx.arm.joint_positions() - ctx.arm.home)) < 0.05


def test_relocate_refuses_unknown_objects_and_bad_places() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        with pytest.raises(ManipulationError):
            RelocateSkill(ctx, "anvil", (0.5, 0.0))
        with pytest.raises(ValueError, match="expected \\(x, y\\) finite"):
            RelocateSkill(ctx, "wood_long_endPoint", (0.5, float("nan")))
