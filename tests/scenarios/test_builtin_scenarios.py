"""The built-in scenarios end to end, headless: perceive -> score -> plan -> execute -> replan.

Scores come from the ``fast`` perception models (trained once per session), so rankings are
those of small models; the physics judges every construction. The default scenario runs in the
normal suite; the others are slow (``--slow``).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from toolsmith.executive.behaviours.base import ExecutiveSettings
from toolsmith.executive.live_scores import load_components
from toolsmith.executive.runner import RunResult, run_scenario
from toolsmith.executive.trace import TraceWriter, read_trace
from toolsmith.worlds.scenario import DEFAULT_SCENARIO, builtin_scenarios

BUDGET = 4


def _run(name: str, models: Path, trace_path: Path) -> RunResult:
    with TraceWriter(trace_path) as trace:
        result = run_scenario(
            name,
            load_components(models),
            ExecutiveSettings(budget=BUDGET),
            trace=trace,
            handle_interrupts=False,
            trace_path=trace_path,
        )
        trace.close(result.summary())
    return result


def _check_consistent(result: RunResult, trace_path: Path) -> None:
    """The report, the attempts and the trace tell the same story."""
    events = read_trace(trace_path)
    summary = events[-1]
    assert summary["event"] == "summary" and summary["complete"] is True
    assert summary["success"] == result.success
    attempts = [e for e in events if e["event"] == "attempt"]
    assert [a["outcome"] for a in attempts] == [a.outcome for a in result.attempts]
    if result.success:
        assert result.attempts[-1].outcome == "success"
        assert all(a.failed for a in result.attempts[:-1])
    else:
        assert result.outcome in ("budget", "exhausted")
        assert result.failed_attempts == len(result.attempts)
    assert result.failed_attempts <= BUDGET


def test_the_default_scenario_runs_end_to_end(fast_models: Path, tmp_path: Path) -> None:
    trace_path = tmp_path / "default.jsonl"
    result = _run(DEFAULT_SCENARIO, fast_models, trace_path)
    _check_consistent(result, trace_path)
    assert result.success, result.reason
    assert result.attempts[-1].measured["pancake_normal_z"] < -0.5
    assert set(result.phases) >= {"perceive", "score", "plan", "join", "use"}


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in builtin_scenarios() if n != DEFAULT_SCENARIO])
def test_every_builtin_scenario_runs_to_a_clean_end(
    name: str, fast_models: Path, tmp_path: Path
) -> None:
    trace_path = tmp_path / f"{name}.jsonl"
    result = _run(name, fast_models, trace_path)
    _check_consistent(result, trace_path)
