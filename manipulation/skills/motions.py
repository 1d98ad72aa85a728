"""The task registry: each of the six tasks -> the prop that judges it and its tool motion."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from toolsmith.manipulation.skills.cleaning import rake, squeegee
from toolsmith.manipulation.skills.cooking import flip, scoop
from toolsmith.manipulation.skills.task_motion import TaskMotion
from toolsmith.manipulation.skills.woodworking import hit, screw

TASKS: Mapping[str, tuple[str, TaskMotion]] = MappingProxyType(
    {
        "hit": ("nail", hit),
        "screw": ("screw", screw),
        "flip": ("pan", flip),
        "scoop": ("pot", scoop),
        "rake": ("rake_zone", rake),
        "squeegee": ("pane", squeegee),
    }
)
"""Task (a scenario's tool-use action) -> (the kind of prop whose check judges it, its motion)."""

TASK_PROPS: Mapping[str, str] = MappingProxyType({t: prop for t, (prop, _) in TASKS.items()})
"""Task -> the kind of prop whose check judges it."""

TASK_MOTIONS: Mapping[str, TaskMotion] = MappingProxyType({t: m for t, (_, m) in TASKS.items()})
"""Task -> the motion :class:`~toolsmith.manipulation.skills.use.UseSkill` runs for it."""
