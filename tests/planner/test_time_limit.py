"""Tests of planner.time_limit: one limit over parsing and grounding, on a counted clock."""

from __future__ import annotations

from pathlib import Path

import pytest

from toolsmith.planner.errors import PlannerError
from toolsmith.planner.grounding import POLL_EVERY, ground
from toolsmith.planner.pddl.parsing import parse_domain, parse_problem
from toolsmith.planner.time_limit import TimeLimit, TimeLimitReached

DOMAIN = """(define (domain pairs)
  (:requirements :strips :typing)
  (:types part)
  (:predicates (free ?x - part) (joined ?x - part ?y - part))
  (:action join
    :parameters (?x - part ?y - part)
    :precondition (and (free ?x) (free ?y))
    :effect (and (joined ?x ?y) (not (free ?x)))))
"""


def _problem(parts: int) -> str:
    names = " ".join(f"p{i}" for i in range(parts))
    free = " ".join(f"(free p{i})" for i in range(parts))
    return (
        f"(define (problem many) (:domain pairs) (:objects {names} - part)\n"
        f"  (:init {free}) (:goal (and (joined p0 p1))))\n"
    )


class _CountedClock:
    """A clock that moves ``step`` seconds each time it is read: no wall time involved."""

    def __init__(self, step: float) -> None:
        self.now, self.step, self.reads = 0.0, step, 0

    def __call__(self) -> float:
        self.reads += 1
        self.now += self.step
        return self.now


def _parsed(tmp_path: Path, parts: int) -> tuple[Path, Path]:
    domain, problem = tmp_path / "domain.pddl", tmp_path / "problem.pddl"
    domain.write_text(DOMAIN, encoding="utf-8")
    problem.write_text(_problem(parts), encoding="utf-8")
    return domain, problem


def test_grounding_stops_at_the_limit_before_it_completes(tmp_path: Path) -> None:
    domain_file, problem_file = _parsed(tmp_path, 300)
    domain = parse_domain(domain_file)
    problem = parse_problem(problem_file, domain)
    # Each look at the clock costs 1 s of a 10 s limit: grounding gets about ten polls.
    limit = TimeLimit(10.0, clock=_CountedClock(1.0))
    with pytest.raises(TimeLimitReached) as caught:
        ground(domain, problem, limit=limit)
    reached = caught.value
    assert reached.stage == "grounding"
    assert reached.limit_s == 10.0
    bindings = reached.counts["bindings tried"]
    assert 0 < bindings <= 12 * POLL_EVERY
    assert bindings < 300 + 300 * 300  # far from every binding of join's two parameters
    assert str(reached).startswith("ran out of time while grounding (")
    assert "bindings tried" in str(reached) and "\n" not in str(reached)
    # Without a limit the same task grounds completely.
    assert len(ground(domain, problem).operators) == 300 * 300


def test_parsing_time_counts_against_the_limit(tmp_path: Path) -> None:
    domain_file, _ = _parsed(tmp_path, 3)
    limit = TimeLimit(0.5, clock=_CountedClock(1.0))
    with pytest.raises(TimeLimitReached) as caught:
        parse_domain(domain_file, limit)
    assert caught.value.stage == "parsing"


def test_a_generous_limit_grounds_and_leaves_time(tmp_path: Path) -> None:
    domain_file, problem_file = _parsed(tmp_path, 5)
    clock = _CountedClock(0.001)
    limit = TimeLimit(100.0, clock=clock)
    domain = parse_domain(domain_file, limit)
    task = ground(domain, parse_problem(problem_file, domain, limit), limit=limit)
    assert len(task.operators) > 0
    remaining = limit.remaining()
    assert remaining is not None and 0 < remaining < 100.0


@pytest.mark.parametrize("seconds", [0.0, -1.0])
def test_a_limit_must_be_positive(seconds: float) -> None:
    with pytest.raises(PlannerError, match="time limit must be > 0 seconds"):
        TimeLimit(seconds)


def test_no_limit_never_expires() -> None:
    limit = TimeLimit(None, clock=_CountedClock(1e9))
    limit.check("grounding")
    assert limit.remaining() is None and not limit.expired()
