"""Feature Guided Search across attempts: phi orders constructions, failures and trust."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from toolsmith.planner.errors import ScoreError
from toolsmith.planner.feature_score import TOOLS, ObjectFeatures
from toolsmith.planner.grounding import ground
from toolsmith.planner.pddl.parsing import parse_domain, parse_problem
from toolsmith.planner.planning import PlanStatus, SearchConfig
from toolsmith.planner.replanning import FeatureGuidedPlanner
from toolsmith.planner.search.space import OperatorGroups, SearchSpace

DOMAIN = """
(define (domain shop)
  (:requirements :strips :typing :equality)
  (:types part item)
  (:predicates (has-spatula) (has-ladle) (cooked ?i - item) (served ?i - item))
  (:action join-flip :parameters (?x - part ?y - part)
    :precondition (not (= ?x ?y)) :effect (has-spatula))
  (:action join-scoop :parameters (?x - part ?y - part)
    :precondition (not (= ?x ?y)) :effect (has-ladle))
  (:action flip :parameters (?i - item)
    :precondition (has-spatula) :effect (cooked ?i))
  (:action scoop :parameters (?i - item)
    :precondition (has-ladle) :effect (cooked ?i))
  (:action serve :parameters (?i - item)
    :precondition (cooked ?i) :effect (served ?i)))
"""

PROBLEM = """
(define (problem eggs) (:domain shop)
  (:objects obj0 obj1 obj2 obj3 - part eggs - item)
  (:init)
  (:goal (and (served eggs))))
"""


class DictScores:
    """An in-memory score source: name -> features."""

    def __init__(self, features: dict[str, ObjectFeatures]) -> None:
        self._features = features

    def features(self, name: str) -> ObjectFeatures:
        if name not in self._features:
            raise ScoreError(f"no object {name!r}")
        return self._features[name]


def _features(
    name: str,
    shape: dict[str, float] | None = None,
    handle: float = 0.1,
    material: float = 0.9,
    magnets: int = 1,
) -> ObjectFeatures:
    shape = shape or {}
    return ObjectFeatures(
        name=name,
        shape={t: shape.get(t, 0.1) for t in TOOLS},
        handle=handle,
        material={t: material for t in TOOLS},
        magnets=magnets,
    )


@pytest.fixture()
def task(tmp_path: Path):  # type: ignore[no-untyped-def]
    (tmp_path / "d.pddl").write_text(DOMAIN)
    (tmp_path / "p.pddl").write_text(PROBLEM)
    domain = parse_domain(tmp_path / "d.pddl")
    return ground(domain, parse_problem(tmp_path / "p.pddl", domain))


def _scores(**overrides: ObjectFeatures) -> DictScores:
    base = {
        "good_blade": _features("good_blade", {"flip": 0.9}),
        "poor_blade": _features("poor_blade", {"flip": 0.4}),
        "stick": _features("stick", handle=0.9),
        "foam": _features("foam", {"flip": 0.99}, material=-math.inf),
    }
    base.update(overrides)
    return DictScores(base)


def _construction(planner: FeatureGuidedPlanner) -> tuple[str, str, str, bool]:
    attempt = planner.next_plan()
    assert attempt.result.status is PlanStatus.SOLVED
    assert attempt.candidate is not None
    c = attempt.candidate
    return c.tool, c.action_part, c.handle, attempt.trust


@pytest.mark.parametrize("search", ["astar", "wastar", "gbfs", "ehc", "ucs"])
def test_higher_phi_pair_is_chosen_whatever_the_object_order(task, search: str) -> None:  # type: ignore[no-untyped-def]
    names = ["good_blade", "poor_blade", "stick", "foam"]
    config = SearchConfig(search, "ff" if search != "astar" else "lmcount")
    for order in (names, list(reversed(names))):
        binding = {f"obj{i}": n for i, n in enumerate(order)}
        planner = FeatureGuidedPlanner(task, config, _scores(), binding)
        assert _construction(planner) == ("flip", "good_blade", "stick", True)


def test_a_rejected_pair_is_never_proposed_under_trust_and_is_in_the_untrusted_pass(task) -> None:  # type: ignore[no-untyped-def]
    binding = {"obj0": "foam", "obj1": "good_blade", "obj2": "stick", "obj3": "poor_blade"}
    planner = FeatureGuidedPlanner(task, SearchConfig(), _scores(), binding)
    seen = []
    while True:
        attempt = planner.next_plan()
        if attempt.result.plan is None:
            break
        assert attempt.candidate is not None and attempt.op is not None
        c = attempt.candidate
        seen.append((c.tool, c.action_part, c.handle, attempt.trust))
        planner.record_failure(attempt.op)
    trusted = [s for s in seen if s[3]]
    untrusted = [s for s in seen if not s[3]]
    assert trusted and untrusted
    assert all(part != "foam" for _, part, _, _ in trusted)
    assert any(part == "foam" for _, part, _, _ in untrusted)
    # Escalation starts only after every trusted candidate failed.
    assert seen.index(untrusted[0]) == len(trusted)
    # Untrusted candidates are exactly the rejected ones, ranked by shape alone.
    rejected = {
        (c.tool, c.action_part, c.handle) for c in planner.candidates.values() if c.rejected
    }
    assert {s[:3] for s in untrusted} == rejected
    # Nothing is proposed twice.
    assert len(set(seen)) == len(seen)


def test_no_escalate_keeps_trust_and_gives_up(task) -> None:  # type: ignore[no-untyped-def]
    binding = {"obj0": "foam", "obj1": "good_blade", "obj2": "stick", "obj3": "poor_blade"}
    planner = FeatureGuidedPlanner(task, SearchConfig(), _scores(), binding, escalate=False)
    while (attempt := planner.next_plan()).result.plan is not None:
        assert attempt.trust and attempt.candidate is not None and not attempt.candidate.rejected
        assert attempt.op is not None
        planner.record_failure(attempt.op)
    assert attempt.result.status is PlanStatus.UNSOLVABLE
    assert planner.trust


def test_trusted_phi_ranks_candidates_in_order(task) -> None:  # type: ignore[no-untyped-def]
    binding = {"obj0": "poor_blade", "obj1": "stick", "obj2": "good_blade", "obj3": "foam"}
    planner = FeatureGuidedPlanner(task, SearchConfig(), _scores(), binding, escalate=False)
    scores = []
    while (attempt := planner.next_plan()).result.plan is not None:
        assert attempt.candidate is not None and attempt.op is not None
        scores.append(attempt.candidate.score)
        planner.record_failure(attempt.op)
    assert scores == sorted(scores, reverse=True)
    assert len(scores) == len([c for c in planner.candidates.values() if not c.rejected])


def test_goal_nodes_are_ordered_by_phi_across_tools(task) -> None:  # type: ignore[no-untyped-def]
    # Either tool finishes the task in three steps; the ladle's pair scores higher.
    ladle_bowl = _features("ladle_bowl", {"scoop": 0.95, "flip": 0.05})
    binding = {"obj0": "poor_blade", "obj1": "stick", "obj2": "ladle_bowl", "obj3": "foam"}
    planner = FeatureGuidedPlanner(task, SearchConfig(), _scores(ladle_bowl=ladle_bowl), binding)
    attempt = planner.next_plan()
    assert attempt.result.plan is not None and len(attempt.result.plan) == 3
    assert attempt.candidate is not None
    assert (attempt.candidate.tool, attempt.candidate.action_part) == ("scoop", "ladle_bowl")


def test_a_plan_builds_one_tool(task) -> None:  # type: ignore[no-untyped-def]
    # Both phi are above one step's cost; building the unused tool must still not pay.
    strong = _features("strong", {"flip": 1.0, "scoop": 1.0}, material=1.0)
    stick = _features("stick", handle=1.0)
    binding = {"obj0": "strong", "obj1": "stick", "obj2": "good_blade", "obj3": "poor_blade"}
    planner = FeatureGuidedPlanner(
        task, SearchConfig(), _scores(strong=strong, stick=stick), binding
    )
    plan = planner.next_plan().result.plan
    assert plan is not None
    assert sum(op.name.startswith("join-") for op in plan.operators) == 1


def test_the_space_keeps_one_successor_per_group_with_the_best_phi(task) -> None:  # type: ignore[no-untyped-def]
    groups = OperatorGroups(task)
    joins = [i for i, op in enumerate(task.operators) if op.name == "join-flip"]
    assert len(joins) == 12
    phi = {i: float(k) for k, i in enumerate(joins)}
    space = SearchSpace(task, phi, frozenset({joins[-1]}), groups)
    builds = [s for s in space.successors(task.initial_state) if s[0] in joins]
    assert len(builds) == 1
    assert builds[0][0] == joins[-2] and builds[0][3] == len(joins) - 2


def test_feature_guidance_needs_scores(task) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ScoreError, match="needs a score source"):
        FeatureGuidedPlanner(task, SearchConfig(use_phi=True))


def test_without_scores_constructions_are_tried_in_grounding_order(task) -> None:  # type: ignore[no-untyped-def]
    planner = FeatureGuidedPlanner(task, SearchConfig(use_phi=False))
    seen = []
    for _ in range(5):
        attempt = planner.next_plan()
        assert attempt.symbols is not None and attempt.op is not None
        seen.append(attempt.symbols)
        planner.record_failure(attempt.op)
    assert len(set(seen)) == 5
    assert all(a != b for a, b in seen)


def test_the_heuristic_precomputation_is_reused_across_attempts(task) -> None:  # type: ignore[no-untyped-def]
    cache: dict = {}
    binding = {"obj0": "poor_blade", "obj1": "stick", "obj2": "good_blade", "obj3": "foam"}
    planner = FeatureGuidedPlanner(task, SearchConfig(), _scores(), binding, heuristic_cache=cache)
    for _ in range(3):
        attempt = planner.next_plan()
        assert attempt.op is not None
        planner.record_failure(attempt.op)
    assert len(cache) == 1


def test_the_attempt_carries_its_construction_with_real_names_and_phi(task) -> None:  # type: ignore[no-untyped-def]
    binding = {"obj0": "foam", "obj1": "good_blade", "obj2": "stick", "obj3": "poor_blade"}
    planner = FeatureGuidedPlanner(task, SearchConfig(), _scores(), binding)
    while (attempt := planner.next_plan()).result.plan is not None:
        built, candidate = attempt.construction, attempt.candidate
        assert built is not None and candidate is not None and attempt.op is not None
        assert (built.tool, built.action_part, built.handle) == (
            candidate.tool,
            candidate.action_part,
            candidate.handle,
        )
        assert built.trust == attempt.trust
        expected = candidate.score if attempt.trust else candidate.shape_score
        assert attempt.phi == built.phi == expected and math.isfinite(expected)
        assert planner.task.operators[attempt.op].construction_tool == built.tool
        assert planner.construction_of(attempt.op, attempt.trust) == built
        planner.record_failure(attempt.op)
    assert attempt.construction is None and attempt.phi is None


def test_without_scores_the_construction_has_no_phi(task) -> None:  # type: ignore[no-untyped-def]
    planner = FeatureGuidedPlanner(task, SearchConfig(use_phi=False), binding={"obj0": "plate"})
    attempt = planner.next_plan()
    assert attempt.construction is not None and attempt.phi is None
    assert attempt.construction.phi is None and attempt.construction.trust
    symbols = attempt.symbols
    assert symbols is not None
    assert attempt.construction.pair == tuple(planner.real_name(s) for s in symbols)
    non_join = next(i for i, op in enumerate(task.operators) if op.construction_tool is None)
    with pytest.raises(ValueError, match="is not a construction"):
        planner.construction_of(non_join, True)


def test_the_escalated_search_gets_what_the_trusted_one_left_of_the_limit(  # type: ignore[no-untyped-def]
    task, monkeypatch: pytest.MonkeyPatch
) -> None:
    import toolsmith.planner.replanning as replanning
    from toolsmith.planner.planning import PlanResult

    binding = {"obj0": "foam", "obj1": "good_blade", "obj2": "stick", "obj3": "poor_blade"}
    planner = FeatureGuidedPlanner(task, SearchConfig(time_limit_s=10.0), _scores(), binding)
    while planner.trust:  # use up the trusted candidates
        attempt = planner.next_plan()
        if attempt.trust and attempt.op is not None:
            planner.record_failure(attempt.op)
    planner.trust = True  # back to the moment the trusted search finds nothing left
    limits: list[float | None] = []

    def search(space: SearchSpace, heuristic: object, config: SearchConfig) -> PlanResult:
        limits.append(config.time_limit_s)
        return PlanResult(PlanStatus.UNSOLVABLE, None, 0, 0, 0, 3.5)

    monkeypatch.setattr(replanning, "run_search", search)
    planner.next_plan()
    assert limits == [10.0, pytest.approx(6.5)]
