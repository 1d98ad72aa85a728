"""The task-motion registry: each of the six tasks -> its tool motion."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from toolsmith.manipulation.skills.cleaning import rake, squeegee
from toolsmith.manipulation.skills.cooking import flip, scoop
from toolsmith.manipulation.skills.task_motion import TaskMotion
from toolsmith.manipulation.skills.woodworking import hit, screw

TASK_MOTIONS: Mapping[str, TaskMotion] = MappingProxyType(
    {
        "hit": hit,
        "screw": screw,
        "flip": flip,
        "scoop": scoop,
        "rake": rake,
        "squeegee": squeegee,
    }
)
"""Task -> the motion :class:`~toolsmith.manipulation.skills.use.UseSkill` runs for it."""
