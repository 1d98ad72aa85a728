"""Tests of ``toolsmith plan --json``: the output is valid JSON, non-finite numbers included."""

from __future__ import annotations

import argparse
import json
import math

import pytest

from toolsmith.executive.cli import plan
from toolsmith.executive.cli.plan import finite_json


def test_finite_json_turns_non_finite_floats_into_strings() -> None:
    value = {"phi": -math.inf, "breakdown": {"a": math.inf, "b": 0.5}, "xs": (math.nan, 1)}
    assert finite_json(value) == {
        "phi": "-inf",
        "breakdown": {"a": "inf", "b": 0.5},
        "xs": ["nan", 1],
    }


def test_plan_json_with_an_infinite_score_is_valid_json(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    report = {"plan": None, "phi": -math.inf, "construction": {"breakdown": {"s": math.inf}}}
    monkeypatch.setattr(plan, "_plan_report", lambda args, limit: report)
    code = plan.plan_command(argparse.Namespace(json=True, time_limit=None))
    out = capsys.readouterr().out
    assert code == 1
    assert "Infinity" not in out
    assert json.loads(out) == {
        "plan": None,
        "phi": "-inf",
        "construction": {"breakdown": {"s": "inf"}},
    }
