"""Tests of the world's facts: the prop checks of an adaptability task's two tools."""

from __future__ import annotations

import pytest

from toolsmith.executive.monitor import WorldFacts
from toolsmith.executive.scenario_task import ground_scenario
from toolsmith.worlds.scenario import DATA, load_scenario


@pytest.mark.parametrize(
    ("passing", "fastened", "driven", "turned"),
    [
        ((), False, False, False),
        (("screw",), True, False, True),
        (("hit",), True, True, False),
        (("hit", "screw"), True, True, True),
    ],
)
def test_a_goal_either_tool_adds_holds_when_either_prop_passes(
    passing: tuple[str, ...], fastened: bool, driven: bool, turned: bool
) -> None:
    """The goal (fastened) is added by hit and by screw; proud nail/screw each by one."""
    scene = load_scenario(DATA / "suites" / "adapt-sim" / "adapt-sim-fasten-00.json")
    grounded = ground_scenario(scene)
    facts = WorldFacts(
        grounded.task,
        grounded.binding,
        lambda: None,
        lambda action: action in passing,
        frozenset(grounded.uses),
    )
    index = grounded.task.fact_index
    values = facts.observe()
    assert values[index["(fastened wood-block)"]] is fastened
    assert values[index["(proud nail1 wood-block)"]] is not driven
    assert values[index["(proud screw1 wood-block)"]] is not turned
