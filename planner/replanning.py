"""Feature Guided Search across construction attempts: exclude failures, escalate trust.

The planner keeps the parsed and grounded task and the heuristics' precomputation across
attempts. Each call to :meth:`FeatureGuidedPlanner.next_plan` searches with every failed
construction excluded, from the task's initial state or from a given start state (an executive
replanning after some facts were achieved). While trusted, constructions scored minus infinity
are not allowed and are remembered (O_reject); when a trusted search finds no plan and O_reject
still holds untried constructions, the planner stops trusting the sensors and searches O_reject
by shape score alone (unless escalation is off).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass

from toolsmith.planner.construction import Construction
from toolsmith.planner.errors import ScoreError
from toolsmith.planner.feature_score import (
    FeatureWeights,
    ScoreSource,
    ToolCandidate,
    score_candidate,
)
from toolsmith.planner.heuristics import make_heuristic
from toolsmith.planner.heuristics.base import Heuristic
from toolsmith.planner.planning import PlanResult, PlanStatus, SearchConfig, run_search
from toolsmith.planner.search.space import OperatorGroups, SearchSpace
from toolsmith.planner.task import Task, facts_of

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Attempt:
    """The planner's proposal for one construction attempt.

    Attributes:
        result: The search result (summed over a trusted and an escalated search when both ran).
        trust: Whether the plan was found with trusted sensors.
        op: Index of the plan's construction operator, or ``None`` if the plan builds nothing.
        candidate: The scored construction, when a score source is used.
        symbols: The construction's planning symbols ``(action part, handle)``.
        construction: The construction with real object names, or ``None`` if the plan builds
            nothing.

    """

    result: PlanResult
    trust: bool
    op: int | None = None
    candidate: ToolCandidate | None = None
    symbols: tuple[str, str] | None = None
    construction: Construction | None = None

    @property
    def phi(self) -> float | None:
        """The score the attempt was ranked by (``None`` without scores or when infinite)."""
        return _phi_of(self.candidate, self.trust)


def _combine(first: PlanResult, second: PlanResult) -> PlanResult:
    """Return ``second`` with the effort of ``first`` added."""
    return PlanResult(
        second.status,
        second.plan,
        first.expanded + second.expanded,
        first.generated + second.generated,
        first.evaluated + second.evaluated,
        first.seconds + second.seconds,
    )


@dataclass(frozen=True)
class _Restart:
    """The task re-rooted at another start state, with its own successor cache and heuristics."""

    task: Task
    groups: OperatorGroups
    heuristics: dict[frozenset[int], Heuristic]


class FeatureGuidedPlanner:
    """Plans construction after construction on one grounded task.

    Args:
        task: The grounded task; construction operators are those named ``join-<tool>``.
        config: Search, heuristic and whether phi guides the search.
        scores: The score source; required when ``config.use_phi`` is set.
        binding: Planning symbol -> real object name (identity for unbound symbols).
        weights: Feature-score weights and material threshold.
        escalate: Search O_reject without trust once the trusted candidates are used up.
        heuristic_cache: Heuristics by disabled-operator set, shared with other planners on
            the same task and heuristic (the precomputation does not depend on the scores).
        groups: The task's operator groups and their successor cache, shared likewise.

    Raises:
        ScoreError: Feature guidance without a score source, or an object the source lacks.

    """

    def __init__(
        self,
        task: Task,
        config: SearchConfig,
        scores: ScoreSource | None = None,
        binding: Mapping[str, str] | None = None,
        weights: FeatureWeights | None = None,
        escalate: bool = True,
        heuristic_cache: dict[frozenset[int], Heuristic] | None = None,
        groups: OperatorGroups | None = None,
    ) -> None:
        if config.use_phi and scores is None:
            raise ScoreError("feature-guided search needs a score source (--scores DIR)")
        self.task = task
        self.config = config
        self.escalate = escalate
        self.binding = dict(binding or {})
        self.trust = True
        self.failed: set[int] = set()
        self._heuristics = heuristic_cache if heuristic_cache is not None else {}
        self.groups = groups if groups is not None else OperatorGroups(task)
        self._restarts: dict[int, _Restart] = {}
        self.construction_ops = self.groups.construction_ops
        # An object cannot be joined to itself; such groundings are never proposed.
        self._never = frozenset(
            i for i in self.construction_ops if len(set(task.operators[i].args[:2])) < 2
        )
        self.candidates: dict[int, ToolCandidate] = {}
        if config.use_phi and scores is not None:
            self.candidates = self._score_all(scores, weights or FeatureWeights())

    def real_name(self, symbol: str) -> str:
        """Return the real object bound to a planning symbol (the symbol itself if unbound)."""
        return self.binding.get(symbol, symbol)

    def construction_of(self, op: int, trust: bool) -> Construction:
        """Return construction operator ``op`` as a construction with real names.

        Args:
            op: A construction operator's index.
            trust: Whether the sensors are trusted (which score ranks it).

        Raises:
            ValueError: ``op`` is not a construction operator.

        """
        operator = self.task.operators[op]
        tool = operator.construction_tool
        if tool is None:
            raise ValueError(f"operator {op} {operator.label} is not a construction")
        part, handle = (self.real_name(s) for s in operator.args[:2])
        return Construction(tool, part, handle, trust, _phi_of(self.candidates.get(op), trust))

    def _score_all(self, scores: ScoreSource, weights: FeatureWeights) -> dict[int, ToolCandidate]:
        """Score every construction operator."""
        candidates = {}
        for i in sorted(self.construction_ops - self._never):
            op = self.task.operators[i]
            tool = op.construction_tool or ""
            part, handle = (self.real_name(s) for s in op.args[:2])
            candidates[i] = score_candidate(
                tool, scores.features(part), scores.features(handle), weights
            )
        return candidates

    @property
    def rejected(self) -> frozenset[int]:
        """O_reject: constructions the trusted score rules out."""
        return frozenset(i for i, c in self.candidates.items() if c.rejected)

    def _phi(self, trust: bool) -> dict[int, float] | None:
        """Return the allowed constructions and their phi for a trusted or untrusted search."""
        if not self.config.use_phi:
            return None
        if trust:
            return {i: c.score for i, c in self.candidates.items() if not c.rejected}
        return {i: c.shape_score for i, c in self.candidates.items() if c.rejected}

    def _heuristic(self, space: SearchSpace) -> Heuristic:
        """Return the heuristic for the space's disabled operators, built once per set."""
        key = frozenset(space.disabled)
        if key not in self._heuristics:
            self._heuristics[key] = make_heuristic(self.config.heuristic_name, self.task, key)
        return self._heuristics[key]

    def _search(self, trust: bool, start: int | None = None, spent_s: float = 0.0) -> PlanResult:
        """Run one search with the current exclusions, from ``start`` or the initial state.

        ``spent_s`` is the time an earlier search of the same call took: the config's time limit
        covers the whole call, so this search gets what is left of it.
        """
        excluded = frozenset(self.failed) | self._never
        config = self.config
        if config.time_limit_s is not None and spent_s > 0:
            config = dataclasses.replace(
                config, time_limit_s=max(config.time_limit_s - spent_s, 1e-6)
            )
        if start is None or start == self.task.initial_state:
            space = SearchSpace(self.task, self._phi(trust), excluded, self.groups)
            return run_search(space, self._heuristic(space), config)
        restart = self._restart(start)
        space = SearchSpace(restart.task, self._phi(trust), excluded, restart.groups)
        key = frozenset(space.disabled)
        if key not in restart.heuristics:
            restart.heuristics[key] = make_heuristic(self.config.heuristic_name, restart.task, key)
        return run_search(space, restart.heuristics[key], config)

    def _restart(self, start: int) -> _Restart:
        """Return the task that starts in ``start`` (same operators and indices), built once."""
        if start not in self._restarts:
            task = dataclasses.replace(self.task, init=frozenset(facts_of(start)))
            self._restarts[start] = _Restart(task, OperatorGroups(task), {})
        return self._restarts[start]

    def next_plan(self, start: int | None = None) -> Attempt:
        """Search for the next plan, escalating to untrusted scores when trust runs out.

        Args:
            start: The state (a fact bitset of ``task``) to plan from; default the task's
                initial state. Operator indices, failures and scores carry over, so facts an
                executive already achieved are kept.

        Returns:
            The proposal; its result is UNSOLVABLE when no construction is left.

        """
        result = self._search(self.trust, start)
        untried = self.rejected - self.failed
        if (
            result.status is PlanStatus.UNSOLVABLE
            and self.trust
            and self.escalate
            and self.config.use_phi
            and untried
        ):
            logger.info("trusted candidates used up; searching %d rejected ones", len(untried))
            self.trust = False
            # One time limit over the call: the escalated search gets what the first one left.
            result = _combine(result, self._search(False, start, spent_s=result.seconds))
        return self._attempt(result)

    def _attempt(self, result: PlanResult) -> Attempt:
        """Wrap a result with the construction its plan makes."""
        if result.plan is None:
            return Attempt(result, self.trust)
        joins = [i for i in result.plan.indices if i in self.construction_ops]
        if not joins:
            return Attempt(result, self.trust)
        op = joins[-1]
        symbols = tuple(self.task.operators[op].args[:2])
        return Attempt(
            result,
            self.trust,
            op,
            self.candidates.get(op),
            (symbols[0], symbols[1]),
            self.construction_of(op, self.trust),
        )

    def record_failure(self, op: int) -> None:
        """Exclude construction operator ``op`` from every later search."""
        if op not in self.construction_ops:
            raise ValueError(f"operator {op} is not a construction")
        self.failed.add(op)


def _phi_of(candidate: ToolCandidate | None, trust: bool) -> float | None:
    """Return the score a construction is ranked by, for reports (``None`` without scores)."""
    if candidate is None:
        return None
    value = candidate.score if trust else candidate.shape_score
    return None if math.isinf(value) else value
