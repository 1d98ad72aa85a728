"""The use skill for the six tools: a good construction passes its prop's physical check and a
plainly bad one fails it (DIRECT worlds; all but the cheapest cases are marked slow)."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
from skill_worlds import custom_scenario, skill_world

from toolsmith.manipulation.errors import ManipulationError
from toolsmith.manipulation.skills import CancelToken, JoinSkill, UseSkill, run_skill
from toolsmith.worlds.scenario import Scenario


@dataclass(frozen=True)
class Case:
    task: str
    scenario: str | Scenario
    part: str
    handle: str
    quantity: str


def _custom(base: str, part: tuple[str, float, float, float], handle: str) -> Scenario:
    return custom_scenario(base, {part[0]: part[1:], handle: (0.5, 0.35, 0.0)})


GOOD = [
    Case("hit", "woodworking-hit-nail", "metal_square", "wood_long_endPoint", "nail_depth_mm"),
    Case("screw", "woodworking-screw-slot", "coin", "pliers", "screw_turn_deg"),
    Case("flip", "cooking-flip-eggs", "metal_square", "tongs", "pancake_normal_z"),
    Case(
        "scoop", "cooking-scoop-soup", "steel_bowl_small", "wood_long_endPoint", "spheres_in_bowl"
    ),
    Case("rake", "cleaning-rake-blocks", "plastic_claw", "tongs", "items_in_zone"),
    Case(
        "squeegee",
        "cleaning-squeegee-pane",
        "yellow_foam",
        "screwdriver_large",
        "dirt_wiped_fraction",
    ),
]
"""The scenarios' intended constructions."""

BAD = [
    # a foam hammer head (pierced on a screwdriver): the blow has no momentum
    Case("hit", "woodworking-hit-nail", "yellow_foam", "screwdriver_small", "nail_depth_mm"),
    # a 16 mm wooden piece cannot enter the 4 mm slot and only rubs on the screw head
    Case("screw", "woodworking-screw-slot", "wood_L_shape", "pliers", "screw_turn_deg"),
    # a 2 cm clip is too narrow a spatula to carry the egg over
    Case(
        "flip",
        _custom("cooking-flip-eggs", ("plastic_clip", 0.45, 0.1, 0.0), "tongs"),
        "plastic_clip",
        "tongs",
        "pancake_normal_z",
    ),
    # a flat piece as a ladle: the beans roll off
    Case(
        "scoop",
        _custom("cooking-scoop-soup", ("metal_square", 0.5, 0.05, 0.0), "wood_long_endPoint"),
        "metal_square",
        "wood_long_endPoint",
        "spheres_in_bowl",
    ),
    # an 8 mm hair clip as a rake head catches nothing
    Case(
        "rake",
        _custom("cleaning-rake-blocks", ("metal_hair_clip", 0.4, 0.1, 90.0), "tongs"),
        "metal_hair_clip",
        "tongs",
        "items_in_zone",
    ),
    # the same clip as a squeegee blade leaves the dirt beside its narrow path
    Case(
        "squeegee",
        _custom("cleaning-squeegee-pane", ("metal_hair_clip", 0.45, 0.1, 90.0), "tongs"),
        "metal_hair_clip",
        "tongs",
        "dirt_wiped_fraction",
    ),
]
"""Constructions that join but cannot do the job."""

FAST = {("hit", True), ("hit", False), ("flip", True)}
"""Cases cheap enough for the default suite (a few seconds each)."""


def _param(case: Case, good: bool) -> object:
    marks = () if (case.task, good) in FAST else (pytest.mark.slow,)
    label = f"{case.task}-{'good' if good else 'bad'}-{case.part}"
    return pytest.param(case, good, id=label, marks=marks)


CASES = [_param(case, True) for case in GOOD] + [_param(case, False) for case in BAD]


@pytest.mark.parametrize(("case", "good"), CASES)
def test_tool_outcome_comes_from_the_prop(case: Case, good: bool) -> None:
    with skill_world(case.scenario) as (world, ctx):
        joined = run_skill(JoinSkill(ctx, case.part, case.handle))
        assert joined.success, joined.reason
        used = run_skill(UseSkill(ctx, joined.tool, case.task))
        check = world.props[0].check()
        assert used.success is good is check.success, used.reason
        assert used.measured[case.quantity] == pytest.approx(check.measured[case.quantity])
        assert used.reason.endswith("success" if good else "failure")
        assert used.sim_time_s > 1.0 and used.duration_s > 0.0


def test_hammer_blow_is_a_fast_swing_not_a_press() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        joined = run_skill(JoinSkill(ctx, "metal_square", "wood_long_endPoint"))
        used = run_skill(UseSkill(ctx, joined.tool, "hit"))
        assert 1.0 <= used.measured["impact_speed_m_s"] <= 1.6
        assert used.measured["nail_depth_mm"] >= 5.0


def test_use_checks_its_inputs() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        with pytest.raises(ManipulationError, match=r"unknown task 'saw' \(valid: hit, screw"):
            UseSkill(ctx, None, "saw")
        with pytest.raises(ManipulationError, match=r"no 'pan' prop \(props: nail\)"):
            UseSkill(ctx, None, "flip")
        result = run_skill(UseSkill(ctx, None, "hit"))
        assert not result.success and result.reason == "the hand holds no tool"


def test_cancel_mid_use_stops_the_arm_and_restores_collisions() -> None:
    with skill_world("woodworking-hit-nail") as (_, ctx):
        joined = run_skill(JoinSkill(ctx, "metal_square", "wood_long_endPoint"))
        assert joined.success, joined.reason
        result = run_skill(UseSkill(ctx, joined.tool, "hit"), CancelToken(after_sim_s=0.4))
        assert (
            result.cancelled and result.reason == "cancelled while raising the head over the nail"
        )
        assert float(abs(ctx.arm.joint_velocities()).max()) < 0.02
        held = ctx.held
        assert held is not None and held.broken is None
        assert not any(pair[1] in ctx.props[0].body_ids for pair in held.ignored_pairs)


@pytest.mark.parametrize("case", [GOOD[0], GOOD[-1]], ids=lambda c: c.task)
def test_join_and_use_are_deterministic(case: Case) -> None:
    # The hammer, and the squeegee whose forty grit balls wake, slide and sleep again.
    outcomes = []
    for _ in range(2):
        with skill_world(case.scenario) as (world, ctx):
            joined = run_skill(JoinSkill(ctx, case.part, case.handle))
            used = run_skill(UseSkill(ctx, joined.tool, case.task))
            outcomes.append((used.measured[case.quantity], used.sim_time_s, world.state_hash()))
    assert outcomes[0] == outcomes[1]
