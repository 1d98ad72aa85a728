"""Honest metrics of a simulated sweep: confidence intervals over scenes, checks apart from physics.

A suite scene runs as several perturbed copies (``bench sim --seeds``), so its cases are not
independent: :func:`bootstrap_mean` resamples *scenes* (every copy of a drawn scene goes with
it) to give a 95 % percentile interval of a mean over cases. A failed attempt is either an
instant rule check of what the robot is given (``no magnet on X``; no physics spent) or a
physical failure, and a physical failure has a cause (:data:`ATTEMPT_CAUSES`: a part that does
not fit the jaws counts, since that check reads the part's true size); :func:`config_metrics`
keeps them apart. Under ``--budget`` every count is capped, so the means are restricted means
and :func:`summary` says how many cases the cap stopped.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from toolsmith.executive.failures import classify
from toolsmith.executive.lab.scene_verification import works_needed
from toolsmith.planner.case_record import CaseAttempt, CaseRecord
from toolsmith.planner.construction import Outcome

BUDGET = 10
"""The budget of failed attempts a case counts as solved within (the issue's target)."""

RESAMPLES = 2000
"""Bootstrap resamples of the scenes."""

_COPY = re.compile(r"-copy\d+$")


def scene_of(case: str) -> str:
    """Return the suite scene a case runs: ``paper-sim-hit-03-copy1`` -> ``paper-sim-hit-03``.

    Args:
        case: The case's name.
    """
    return _COPY.sub("", case)


ATTEMPT_CAUSES = ("rule", "jaw_fit", "reach", "grasp", "use_short", "vetoed")
"""Why a failed ``bench sim`` attempt failed. ``rule``: an instant check of what the robot is
given (no magnet on X, no tip, no jaws), which no physics spends; ``jaw_fit``: the join's check,
before any motion, that the part fits the jaws, made on the part's true size, so a real arm
finds it out only by trying: it counts with the physical failures; then the physical causes of
:data:`executive.failures.CAUSES` and the operator's veto. (The build's trials
record both checks as ``precheck``: a failing trial fails either way.)"""


def attempt_cause(attempt: CaseAttempt) -> str:
    """Return why a failed attempt failed, one of :data:`ATTEMPT_CAUSES`.

    Args:
        attempt: A failed attempt of a ``bench sim`` case.
    """
    if attempt.sim is None:
        return "rule"
    if attempt.sim.outcome is Outcome.SUCCESS:
        return "use_short"  # not a failure; asked of a failed attempt only
    failure = classify(attempt.sim.outcome, attempt.sim.reason)
    if failure.cause == "precheck":
        return "rule" if failure.kind == "rule" else "jaw_fit"
    return failure.cause


def failed_attempts(case: CaseRecord) -> list[CaseAttempt]:
    """Return the case's failed attempts.

    Args:
        case: The case.
    """
    return [a for a in case.attempts if a.sim is None or a.sim.outcome is not Outcome.SUCCESS]


def physical_failures(case: CaseRecord) -> float:
    """Return the case's failed attempts that were not rule checks (nor vetoes).

    A jaw-fit check counts: it is made on the part's true size (see :data:`ATTEMPT_CAUSES`).

    Args:
        case: The case.
    """
    return float(sum(attempt_cause(a) not in ("rule", "vetoed") for a in failed_attempts(case)))


def attempt_kind(attempt: CaseAttempt) -> str:
    """Return a failed attempt's kind: as recorded, else classified from its reason.

    Older files hold no kind; :func:`executive.failures.classify` gives it from the outcome and
    the reason, as the executive does.

    Args:
        attempt: A failed attempt of a ``bench sim`` case.
    """
    if attempt.sim is None:
        return "rule"
    if attempt.sim.kind:
        return attempt.sim.kind
    return classify(attempt.sim.outcome, attempt.sim.reason).kind


def execution_failures(case: CaseRecord) -> float:
    """Return the case's failed attempts the arm, not the pair, failed (after its recoveries).

    The kind of :func:`executive.failures.classify`: no reach, a collision, no grip, no room.

    Args:
        case: The case.
    """
    return float(sum(attempt_kind(a) == "execution" for a in failed_attempts(case)))


def truth_lost_to_execution(case: CaseRecord) -> bool:
    """Return whether the case's recorded truth pair failed by the arm, not the pair.

    The issue-18 check: a construction physics says works, given up after an execution failure
    (and its recoveries). False for a case without a recorded truth.

    Args:
        case: The case.
    """
    truth = case.sim.truth if case.sim is not None else None
    if truth is None:
        return False
    return any(
        (a.action_part, a.handle) == truth and attempt_kind(a) == "execution"
        for a in failed_attempts(case)
    )


def recoveries(case: CaseRecord) -> int:
    """Return how many times the case's plans were started again after an execution failure.

    Args:
        case: The case.
    """
    return sum(a.sim.recoveries for a in case.attempts if a.sim is not None)


def rule_checks(case: CaseRecord) -> float:
    """Return the case's failed attempts that were rule checks (no physics spent).

    Args:
        case: The case.
    """
    return float(sum(attempt_cause(a) == "rule" for a in failed_attempts(case)))


@dataclass(frozen=True)
class Interval:
    """A mean and its 95 % bootstrap interval.

    Attributes:
        mean: The mean over cases.
        low: The 2.5th percentile of the resampled means.
        high: The 97.5th percentile.
    """

    mean: float
    low: float
    high: float

    def to_json(self) -> dict[str, Any]:
        """Return ``{"mean", "ci95": [low, high]}``, rounded."""
        return {"mean": round(self.mean, 4), "ci95": [round(self.low, 4), round(self.high, 4)]}

    def describe(self) -> str:
        """Return ``2.31 [1.80, 2.90]``."""
        return f"{self.mean:.2f} [{self.low:.2f}, {self.high:.2f}]"


def bootstrap_mean(
    values: Mapping[str, Sequence[float]], resamples: int = RESAMPLES, seed: int = 0
) -> Interval:
    """Return the mean over cases and its 95 % interval, resampling scenes with replacement.

    Args:
        values: Scene -> the values of its cases (one per copy).
        resamples: Bootstrap resamples.
        seed: The resampling seed (fixed: the same results give the same interval).

    Raises:
        ValueError: No values.
    """
    groups = [np.asarray(v, dtype=np.float64) for v in values.values() if len(v)]
    if not groups:
        raise ValueError("bootstrap_mean: no values")
    sums = np.array([g.sum() for g in groups])
    counts = np.array([g.size for g in groups], dtype=np.float64)
    mean = float(sums.sum() / counts.sum())
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, len(groups), size=(resamples, len(groups)))
    means = sums[picks].sum(axis=1) / counts[picks].sum(axis=1)
    low, high = np.percentile(means, [2.5, 97.5])
    return Interval(mean, float(low), float(high))


CaseValue = Callable[[CaseRecord], float]
"""A number read off a case (its failed attempts, its physical failures, ...)."""


def by_scene(cases: Sequence[CaseRecord], value: CaseValue) -> dict[str, list[float]]:
    """Return scene -> ``value(case)`` of each of its cases (the bootstrap's groups).

    Args:
        cases: The cases.
        value: What to read off each case.
    """
    out: dict[str, list[float]] = {}
    for case in cases:
        out.setdefault(scene_of(case.case), []).append(float(value(case)))
    return out


def config_metrics(
    cases: Sequence[CaseRecord], config: str, budget: int = BUDGET, cap: int | None = None
) -> dict[str, Any]:
    """Return one config's metrics over its cases.

    Args:
        cases: The cases (of any configs).
        config: The config to describe.
        budget: The k of "solved within k failed attempts" (the issue's 10).
        cap: The run's ``--budget`` (cases stopped after that many failed attempts), or None.

    Returns:
        ``cases``, ``scenes``, ``solved``, ``solved_within_budget`` (cases, with ``budget``),
        ``scenes_solved_within_budget`` (scenes solved within it in as many of their copies as
        a pair needs to work: 2 of 3), ``run_budget`` (``cap``) and ``censored`` (unsolved
        cases the cap stopped: their counts are lower bounds), ``failed_attempts``,
        ``physical_failures``, ``rule_checks``, ``execution_failures`` (physical failures of the
        arm, not the pair, that its recoveries did not mend), ``solved_fraction`` and
        ``solved_first_try`` (each a mean with its 95 % interval over scenes), ``recoveries``
        (plans started again after an execution failure, summed over cases),
        ``truth_lost_to_execution`` (cases whose recorded truth pair failed by the arm:
        :func:`truth_lost_to_execution`) and ``causes`` (failed attempts by
        :data:`ATTEMPT_CAUSES`, summed over cases).
    """
    group = [c for c in cases if c.config == config]
    if not group:
        raise ValueError(f"no cases of config {config!r}")
    causes = dict.fromkeys(ATTEMPT_CAUSES, 0)
    for case in group:
        for attempt in failed_attempts(case):
            causes[attempt_cause(attempt)] += 1
    within = by_scene(group, lambda c: c.success and c.failed_attempts <= budget)
    scenes_within = sum(sum(v) >= works_needed(len(v)) for v in within.values())
    return {
        "cases": len(group),
        "scenes": len(within),
        "solved": sum(c.success for c in group),
        "budget": budget,
        "solved_within_budget": int(sum(sum(v) for v in within.values())),
        "scenes_solved_within_budget": scenes_within,
        "run_budget": cap,
        "censored": sum(c.status == "budget" for c in group),
        "solved_fraction": bootstrap_mean(by_scene(group, lambda c: c.success)).to_json(),
        "failed_attempts": bootstrap_mean(by_scene(group, lambda c: c.failed_attempts)).to_json(),
        "physical_failures": bootstrap_mean(by_scene(group, physical_failures)).to_json(),
        "rule_checks": bootstrap_mean(by_scene(group, rule_checks)).to_json(),
        "execution_failures": bootstrap_mean(by_scene(group, execution_failures)).to_json(),
        "recoveries": sum(recoveries(c) for c in group),
        "truth_lost_to_execution": sum(truth_lost_to_execution(c) for c in group),
        "solved_first_try": bootstrap_mean(by_scene(group, _solved_first)).to_json(),
        "causes": causes,
    }


Pairing = Callable[[CaseRecord, CaseRecord], bool]
"""Which pairs of cases count (the config's case first, then the baseline's)."""


def paired_cases(
    cases: Sequence[CaseRecord], config: str, baseline: str, only: Pairing | None = None
) -> list[tuple[CaseRecord, CaseRecord]]:
    """Return (config's case, baseline's case) for every case name that ran under both.

    Sorted by name; ``only`` keeps the pairs it accepts.
    """
    first = {c.case: c for c in cases if c.config == config}
    second = {c.case: c for c in cases if c.config == baseline}
    pairs = [(first[name], second[name]) for name in sorted(set(first) & set(second))]
    return [pair for pair in pairs if only is None or only(*pair)]


def paired_difference(
    cases: Sequence[CaseRecord],
    config: str,
    baseline: str,
    value: CaseValue = physical_failures,
    only: Pairing | None = None,
) -> Interval | None:
    """Return the mean per-case difference ``config - baseline`` and its 95 % interval.

    Cases are paired by name (:func:`paired_cases`: the same copy of the same scene ran under
    both); the scenes are resampled, every pair of a scene with it. None when no pair is left.
    """
    differences: dict[str, list[float]] = {}
    for ours, theirs in paired_cases(cases, config, baseline, only):
        delta = float(value(ours)) - float(value(theirs))
        differences.setdefault(scene_of(ours.case), []).append(delta)
    return bootstrap_mean(differences) if differences else None


def _solved_within(case: CaseRecord) -> float:
    """1 when the case was solved within :data:`BUDGET` failed attempts, else 0."""
    return float(case.success and case.failed_attempts <= BUDGET)


def _solved_first(case: CaseRecord) -> float:
    """1 when the case's first construction did the job, else 0."""
    return float(case.success and case.failed_attempts == 0)


PAIRED_VALUES: dict[str, tuple[CaseValue, Pairing | None]] = {
    "failed_attempts": (lambda c: float(c.failed_attempts), None),
    "physical_failures": (physical_failures, None),
    "physical_failures_both_solved": (physical_failures, lambda a, b: a.success and b.success),
    "solved_within_budget": (_solved_within, None),
    "solved_first_try": (_solved_first, None),
}
"""What :func:`paired_vs` compares: name -> (the value read off each case, which pairs count).

``physical_failures_both_solved`` keeps the cases both configs solved: no count there is
capped by the run's ``--budget``, but the cases are chosen by their outcome."""


def paired_vs(cases: Sequence[CaseRecord], config: str, baseline: str) -> dict[str, Any]:
    """Return each :data:`PAIRED_VALUES` difference ``config - baseline`` (None: no pairs)."""
    out: dict[str, Any] = {}
    for key, (value, only) in PAIRED_VALUES.items():
        delta = paired_difference(cases, config, baseline, value, only)
        out[key] = None if delta is None else delta.to_json()
    return out


def summary(
    cases: Sequence[CaseRecord], configs: Sequence[str], cap: int | None = None
) -> dict[str, Any]:
    """Return every config's metrics (configs without cases left out).

    With ``random`` among them, each other config also gets ``physical_vs_random``: the paired
    per-case difference in physical failures, with its 95 % interval over scenes, and
    ``vs_random``: every paired difference of :func:`paired_vs`. Under a ``cap`` (the run's
    ``--budget``) every count is capped at it, so the means are restricted means (capped at
    ``cap``) and the differences are theirs, but for ``physical_failures_both_solved``.

    Args:
        cases: The run's cases.
        configs: The configs to describe, in order.
        cap: The run's ``--budget``, or None.
    """
    present = {c.config for c in cases}
    out = {name: config_metrics(cases, name, cap=cap) for name in configs if name in present}
    if "random" in out:
        for name in out:
            if name != "random":
                delta = paired_difference(cases, name, "random")
                out[name]["physical_vs_random"] = delta.to_json() if delta is not None else None
                out[name]["vs_random"] = paired_vs(cases, name, "random")
    return out


def interval(metrics: Mapping[str, Any], key: str) -> Interval:
    """Return a metric of :func:`config_metrics` as an :class:`Interval`."""
    value = metrics[key]
    return Interval(float(value["mean"]), float(value["ci95"][0]), float(value["ci95"][1]))
