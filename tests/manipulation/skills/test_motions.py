"""Tests of manipulation.skills.motions: the task-motion registry covers the six tasks."""

from __future__ import annotations

import inspect

import pytest

from toolsmith.manipulation.skills.motions import TASK_MOTIONS, TASKS
from toolsmith.manipulation.skills.use import TASK_PROPS


def test_the_registry_has_a_motion_for_each_task_of_the_props() -> None:
    assert list(TASK_MOTIONS) == list(TASK_PROPS)
    assert len(TASK_MOTIONS) == 6


@pytest.mark.parametrize(
    ("task", "module"),
    [
        ("hit", "woodworking"),
        ("screw", "woodworking"),
        ("flip", "cooking"),
        ("scoop", "cooking"),
        ("rake", "cleaning"),
        ("squeegee", "cleaning"),
    ],
)
def test_each_task_runs_its_domains_generator_of_the_same_name(task: str, module: str) -> None:
    motion = TASK_MOTIONS[task]
    assert inspect.isgeneratorfunction(motion)
    assert motion.__name__ == task
    assert motion.__module__ == f"toolsmith.manipulation.skills.{module}"


def test_the_props_and_motions_come_from_one_table() -> None:
    assert dict(TASK_PROPS) == {task: prop for task, (prop, _) in TASKS.items()}
    assert dict(TASK_MOTIONS) == {task: motion for task, (_, motion) in TASKS.items()}
    assert TASK_PROPS["scoop"] == "pot" and TASK_PROPS["squeegee"] == "pane"
