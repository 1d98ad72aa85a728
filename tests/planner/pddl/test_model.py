"""Tests of planner.pddl.model: the type hierarchy and its checks."""

from __future__ import annotations

import re

import pytest

from toolsmith.planner.errors import PDDLSemanticError
from toolsmith.planner.pddl.model import Domain


def hierarchy() -> Domain:
    types = {"tool": "object", "hammer": "tool", "mallet": "hammer", "place": "object"}
    return Domain("d", frozenset({"typing"}), types, {}, {}, ())


@pytest.mark.parametrize(
    ("child", "ancestor", "expected"),
    [
        ("mallet", "mallet", True),
        ("mallet", "hammer", True),
        ("mallet", "tool", True),
        ("mallet", "object", True),
        ("hammer", "mallet", False),
        ("tool", "hammer", False),
        ("place", "tool", False),
        ("tool", "place", False),
        ("object", "object", True),
        ("object", "tool", False),
        ("unknown", "tool", False),
        ("unknown", "object", True),
    ],
)
def test_is_subtype(child: str, ancestor: str, expected: bool) -> None:
    assert hierarchy().is_subtype(child, ancestor) is expected


def test_type_cycle_is_refused() -> None:
    with pytest.raises(PDDLSemanticError, match="type cycle"):
        Domain("d", frozenset(), {"a": "b", "b": "a"}, {}, {}, (), "cyc.pddl")


def test_type_with_unknown_parent_is_refused() -> None:
    with pytest.raises(PDDLSemanticError, match=re.escape("cyc.pddl: type a has unknown parent")):
        Domain("d", frozenset(), {"a": "b"}, {}, {}, (), "cyc.pddl")
