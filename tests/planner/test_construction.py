"""The construction value, the attempt outcomes and the one wording of trust."""

from __future__ import annotations

import math

import pytest

from toolsmith.planner.construction import (
    TRUSTED_WORDS,
    UNTRUSTED_WORDS,
    Construction,
    Outcome,
    trust_words,
)
from toolsmith.planner.task import Operator


def test_a_construction_describes_its_score_and_trust() -> None:
    built = Construction("flip", "metal_square", "tongs", True, 0.8125)
    assert built.pair == ("metal_square", "tongs")
    assert built.label == "(join-flip metal_square tongs)"
    assert built.describe_score() == "phi 0.812, trusted sensors"
    shape = Construction("flip", "metal_square", "tongs", False, None)
    assert shape.describe_score() == "no feature score, sensors not trusted (shape only)"


def test_trust_has_one_wording() -> None:
    assert trust_words(True) == TRUSTED_WORDS == "trusted sensors"
    assert trust_words(False) == UNTRUSTED_WORDS == "sensors not trusted (shape only)"


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"tool": ""}, r"tool: expected a non-empty string"),
        ({"action_part": "two words"}, r"action_part: expected an object name without spaces"),
        ({"handle": ""}, r"handle: expected an object name"),
        ({"trust": 1}, r"trust: expected a bool, got 1"),
        ({"phi": math.inf}, r"phi: expected a finite number or None, got inf"),
        ({"phi": math.nan}, r"phi: expected a finite number or None, got nan"),
        ({"phi": True}, r"phi: expected a finite number or None, got True"),
    ],
)
def test_a_bad_construction_is_refused(fields: dict[str, object], message: str) -> None:
    base: dict[str, object] = {
        "tool": "hit",
        "action_part": "coin",
        "handle": "pliers",
        "trust": True,
        "phi": 1.0,
    }
    with pytest.raises(ValueError, match=message):
        Construction(**{**base, **fields})  # type: ignore[arg-type]


def test_outcomes_keep_the_stored_names() -> None:
    assert [o.value for o in Outcome] == ["success", "attach_failed", "use_failed", "vetoed"]
    assert Outcome("vetoed") is Outcome.VETOED and Outcome.SUCCESS == "success"


def test_an_operator_names_the_tool_it_builds() -> None:
    join = Operator("join-flip", ("obj1", "obj2"), (), (), (1,), ())
    assert join.construction_tool == "flip"
    assert Operator("flip", ("obj1",), (), (), (2,), ()).construction_tool is None
