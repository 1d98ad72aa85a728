"""The case record of a results file: one (case, config) run of ``bench real`` or ``bench sim``.

This module owns the ``cases`` entries of a results JSON: :meth:`CaseRecord.to_json` writes one
and :meth:`CaseRecord.from_json` reads and validates one, so the two benchmarks and the report
share one description of the format. ``bench real`` writes the base fields; ``bench sim`` adds
the simulated run's fields (:class:`SimCase`) and per attempt its outcome (:class:`SimAttempt`).
Files written before adaptability tasks lack ``first_tool`` and ``task`` (:class:`TaskChoice`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TypeVar

from toolsmith.planner.construction import Outcome
from toolsmith.planner.errors import PlannerError

JSONObject = Mapping[str, object]
"""A parsed JSON object."""

_T = TypeVar("_T")


class CaseRecordError(PlannerError):
    """A case record is malformed: not an object, a field missing or of the wrong type."""


def _get(raw: JSONObject, name: str, where: str) -> object:
    """Return field ``name`` of ``raw`` or raise naming it."""
    if name not in raw:
        raise CaseRecordError(f"{where}: missing field {name!r}")
    return raw[name]


def _typed(raw: JSONObject, name: str, kind: type[_T], where: str, optional: bool = False) -> _T:
    """Return field ``name`` checked to be a ``kind`` (bool is no number; an int is a float)."""
    value = _get(raw, name, where)
    if value is None and optional:
        return value  # type: ignore[return-value]
    if kind is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if ok and not math.isfinite(value):  # type: ignore[arg-type]
            raise CaseRecordError(
                f"{where}: field {name!r}: expected a finite number, got {value!r}"
            )
    else:
        ok = isinstance(value, kind) and (kind is bool or not isinstance(value, bool))
    if not ok:
        raise CaseRecordError(f"{where}: field {name!r}: expected {kind.__name__}, got {value!r}")
    if kind is int and value < 0:  # type: ignore[operator]
        expected = "expected a whole number >= 0"
        raise CaseRecordError(f"{where}: field {name!r}: {expected}, got {value!r}")
    return value  # type: ignore[return-value]


def _pair(value: object, name: str, where: str) -> tuple[str, str] | None:
    """Return a ``[action_part, handle]`` list as a pair (None stays None)."""
    if value is None:
        return None
    if not isinstance(value, list) or len(value) != 2 or not all(isinstance(v, str) for v in value):
        raise CaseRecordError(f"{where}: field {name!r}: expected [part, handle], got {value!r}")
    return value[0], value[1]


@dataclass(frozen=True)
class SimAttempt:
    """What ``bench sim`` adds to an attempt: how physics (or the operator) judged it.

    Attributes:
        outcome: How the attempt ended.
        reason: What happened, for people.
        t_sim: Simulated time of the run when it ended, s.
        recoveries: Times the executive started the attempt's plan again after an execution
            failure (another grasp) before it ended this way; stored only when not 0.
        kind: A failed attempt's kind as the executive judged it (rule, construction,
            execution, vetoed); empty for a success or in older files.
    """

    outcome: Outcome
    reason: str
    t_sim: float
    recoveries: int = 0
    kind: str = ""


@dataclass(frozen=True)
class CaseAttempt:
    """One construction attempt of a case.

    Attributes:
        action_part: The real action part.
        handle: The real handle.
        trust: Whether the sensors were trusted.
        phi: The score it was ranked by, or None.
        nodes_expanded: Nodes the search that proposed it expanded.
        seconds: Wall-clock seconds of that search (differs between runs).
        sim: The simulated attempt's outcome (``bench sim`` only).
    """

    action_part: str
    handle: str
    trust: bool
    phi: float | None
    nodes_expanded: int
    seconds: float
    sim: SimAttempt | None = None

    def to_json(self) -> dict[str, object]:
        """Return the attempt as the results file stores it."""
        out: dict[str, object] = {
            "action_part": self.action_part,
            "handle": self.handle,
            "trust": self.trust,
            "phi": self.phi,
        }
        if self.sim is not None:
            out |= {"outcome": self.sim.outcome.value, "reason": self.sim.reason}
        out |= {"nodes_expanded": self.nodes_expanded, "seconds": self.seconds}
        if self.sim is not None:
            out["t_sim"] = self.sim.t_sim
            if self.sim.recoveries:
                out["recoveries"] = self.sim.recoveries
            if self.sim.kind:
                out["kind"] = self.sim.kind
        return out

    @classmethod
    def from_json(cls, raw: object, where: str, simulated: bool | None = None) -> CaseAttempt:
        """Read one entry of a case's ``attempts``.

        Args:
            raw: The parsed entry.
            where: Where it is, at the start of every message.
            simulated: Whether the case is a ``bench sim`` case (its attempts then need
                ``outcome``, ``reason`` and ``t_sim``; a ``bench real`` case's have none);
                None: whatever the entry holds.

        Raises:
            CaseRecordError: Not an object, or a field missing, of the wrong type or of the
                other benchmark.
        """
        if not isinstance(raw, dict):
            raise CaseRecordError(f"{where}: expected an object, got {raw!r}")
        if simulated is False and "outcome" in raw:
            raise CaseRecordError(f"{where}: field 'outcome': unexpected in a bench real case")
        sim = None
        if "outcome" in raw or simulated:
            outcome = _typed(raw, "outcome", str, where)
            if outcome not in Outcome.__members__.values():
                known = ", ".join(o.value for o in Outcome)
                raise CaseRecordError(f"{where}: field 'outcome': expected one of {known}")
            reason, t_sim = _typed(raw, "reason", str, where), _typed(raw, "t_sim", float, where)
            recoveries = _typed(raw, "recoveries", int, where) if "recoveries" in raw else 0
            kind = _typed(raw, "kind", str, where) if "kind" in raw else ""
            sim = SimAttempt(Outcome(outcome), reason, t_sim, recoveries, kind)
        return cls(
            _typed(raw, "action_part", str, where),
            _typed(raw, "handle", str, where),
            _typed(raw, "trust", bool, where),
            _typed(raw, "phi", float, where, optional=True),
            _typed(raw, "nodes_expanded", int, where),
            _typed(raw, "seconds", float, where),
            sim,
        )


@dataclass(frozen=True)
class TaskChoice:
    """Which tool the run went for (absent from files written before adaptability tasks).

    Attributes:
        first_tool: The tool the first attempt built, or None without attempts.
        task: The scenario's task: its tool, or an adaptability task that allows several.
        right_tools: For an adaptability task, the tools of the scene's working pairs (what
            physics found works there); None when not recorded.
    """

    first_tool: str | None
    task: str
    right_tools: tuple[str, ...] | None = None


@dataclass(frozen=True)
class SimCase:
    """What ``bench sim`` adds to a case: the simulated run.

    Attributes:
        seed: The world's seed.
        truth: The physics-verified construction ``(action_part, handle)``, or None.
        reason: Why the run stopped, for people.
        wall_s: Wall-clock time of the run, s (differs between runs).
        sim_s: Simulated time of the run, s.
        phases_wall_s: Wall time per phase, s (differs between runs).
        tool_built: The tool the successful attempt built, or None.
        choice: The first tool and the task, or None in older files.
    """

    seed: int
    truth: tuple[str, str] | None
    reason: str
    wall_s: float
    sim_s: float
    phases_wall_s: Mapping[str, float] = field(default_factory=dict)
    tool_built: str | None = None
    choice: TaskChoice | None = None

    def __post_init__(self) -> None:
        """Freeze the phases."""
        object.__setattr__(self, "phases_wall_s", MappingProxyType(dict(self.phases_wall_s)))

    def __reduce__(self) -> tuple[type[SimCase], tuple[object, ...]]:
        """Pickle with the phases as a dict (a mappingproxy does not pickle; workers send these)."""
        phases = dict(self.phases_wall_s)
        fields = (self.seed, self.truth, self.reason, self.wall_s, self.sim_s, phases)
        return type(self), (*fields, self.tool_built, self.choice)


@dataclass(frozen=True)
class CaseRecord:
    """One case of a results file: a scene under a config, attempted until it stopped.

    Attributes:
        tool: The tool the case's scene needs.
        domain: The planning domain.
        case: The scene's name.
        config: The search configuration's name.
        success: Whether the task was done.
        trusted_success: Whether it was done by a construction proposed with trusted sensors.
        failed_attempts: Attempts that failed (vetoes included).
        status: Why the case stopped (``success``, ``budget``, ``exhausted``, ...).
        nodes_expanded: Nodes every search expanded.
        plan_length: Steps of the last plan found (0 without one).
        search_seconds: Wall-clock seconds of every search (differs between runs).
        attempts: The attempts, in order.
        sim: The simulated run's fields (``bench sim`` only).
    """

    tool: str
    domain: str
    case: str
    config: str
    success: bool
    trusted_success: bool
    failed_attempts: int
    status: str
    nodes_expanded: int
    plan_length: int
    search_seconds: float
    attempts: tuple[CaseAttempt, ...] = ()
    sim: SimCase | None = None

    def __post_init__(self) -> None:
        """Check that a trusted success is a success.

        Raises:
            CaseRecordError: ``trusted_success`` without ``success``.
        """
        if self.trusted_success and not self.success:
            raise CaseRecordError(f"{self.case} {self.config}: a trusted success must succeed")

    @property
    def wall_s(self) -> float | None:
        """The simulated run's wall time, s (None for ``bench real``)."""
        return self.sim.wall_s if self.sim else None

    @property
    def sim_s(self) -> float | None:
        """The simulated run's simulated time, s (None for ``bench real``)."""
        return self.sim.sim_s if self.sim else None

    @property
    def tool_built(self) -> str | None:
        """The tool built (None for ``bench real`` or when nothing worked)."""
        return self.sim.tool_built if self.sim else None

    @property
    def first_tool(self) -> str | None:
        """The tool the first attempt built (None when not recorded)."""
        return self.sim.choice.first_tool if self.sim and self.sim.choice else None

    @property
    def task(self) -> str | None:
        """The scenario's task (None when not recorded)."""
        return self.sim.choice.task if self.sim and self.sim.choice else None

    @property
    def right_tools(self) -> tuple[str, ...] | None:
        """The tools that work in an adaptability scene (None when not recorded)."""
        return self.sim.choice.right_tools if self.sim and self.sim.choice else None

    def to_json(self) -> dict[str, object]:
        """Return the case as the results file stores it (the same keys, in the same order)."""
        sim = self.sim
        out: dict[str, object] = {
            "tool": self.tool,
            "domain": self.domain,
            "case": self.case,
            "config": self.config,
        }
        if sim is not None:
            out |= {"seed": sim.seed, "truth": list(sim.truth) if sim.truth else None}
        out |= {
            "success": self.success,
            "trusted_success": self.trusted_success,
            "failed_attempts": self.failed_attempts,
            "status": self.status,
        }
        if sim is not None:
            out["reason"] = sim.reason
        out |= {
            "nodes_expanded": self.nodes_expanded,
            "plan_length": self.plan_length,
            "search_seconds": self.search_seconds,
        }
        if sim is not None:
            out |= {
                "wall_s": sim.wall_s,
                "sim_s": sim.sim_s,
                "phases_wall_s": dict(sim.phases_wall_s),
                "tool_built": sim.tool_built,
            }
            if sim.choice is not None:
                out |= {"first_tool": sim.choice.first_tool, "task": sim.choice.task}
                if sim.choice.right_tools is not None:
                    out["right_tools"] = list(sim.choice.right_tools)
        out["attempts"] = [a.to_json() for a in self.attempts]
        return out

    @classmethod
    def from_json(cls, raw: object, where: str, simulated: bool | None = None) -> CaseRecord:
        """Read and validate one entry of a results file's ``cases``.

        Every field is checked for presence and type (numbers finite, counts whole and >= 0),
        a ``bench sim`` case's fields all or none, and a trusted success to be a success.

        Args:
            raw: The parsed entry.
            where: Where it is, at the start of every message (``results.json: cases[3]``).
            simulated: True: a ``bench sim`` case is required (``seed`` and the other simulated
                fields, ``outcome`` in every attempt); False: a ``bench real`` case; None:
                whichever it is (a case with ``seed`` is a simulated one).

        Raises:
            CaseRecordError: Not an object, a field missing, or a field of the wrong type
                (``results.json: cases[3]: missing field 'success'``).
        """
        if not isinstance(raw, dict):
            raise CaseRecordError(f"{where}: expected an object, got {raw!r}")
        if simulated is None:
            simulated = "seed" in raw
        elif not simulated and "seed" in raw:
            raise CaseRecordError(f"{where}: field 'seed': unexpected in a bench real case")
        attempts = _get(raw, "attempts", where)
        if not isinstance(attempts, list):
            raise CaseRecordError(f"{where}: field 'attempts': expected a list, got {attempts!r}")
        tool, domain = _typed(raw, "tool", str, where), _typed(raw, "domain", str, where)
        case, config = _typed(raw, "case", str, where), _typed(raw, "config", str, where)
        success = _typed(raw, "success", bool, where)
        trusted = _typed(raw, "trusted_success", bool, where)
        if trusted and not success:
            raise CaseRecordError(f"{where}: field 'trusted_success': true but 'success' is false")
        sim = _sim_case(raw, where) if simulated else None  # the case's fields before attempts'
        return cls(
            tool,
            domain,
            case,
            config,
            success,
            trusted,
            _typed(raw, "failed_attempts", int, where),
            _typed(raw, "status", str, where),
            _typed(raw, "nodes_expanded", int, where),
            _typed(raw, "plan_length", int, where),
            _typed(raw, "search_seconds", float, where),
            tuple(
                CaseAttempt.from_json(a, f"{where}: attempts[{i}]", simulated)
                for i, a in enumerate(attempts)
            ),
            sim,
        )


def _phases(value: object, where: str) -> dict[str, float]:
    """Return ``phases_wall_s`` checked to map names to seconds."""
    if not isinstance(value, dict) or not all(
        isinstance(k, str) and isinstance(v, int | float) and not isinstance(v, bool)
        for k, v in value.items()
    ):
        expected = "expected {phase: seconds}"
        raise CaseRecordError(f"{where}: field 'phases_wall_s': {expected}, got {value!r}")
    return dict(value)


def _sim_case(raw: JSONObject, where: str) -> SimCase:
    """Read the fields ``bench sim`` adds to a case."""
    choice = None
    if "task" in raw or "first_tool" in raw:  # both or neither (older files have neither)
        right = raw.get("right_tools")
        if right is not None and not (
            isinstance(right, list) and all(isinstance(t, str) and t for t in right)
        ):
            raise CaseRecordError(
                f"{where}: field 'right_tools': expected tool names, got {right!r}"
            )
        choice = TaskChoice(
            _typed(raw, "first_tool", str, where, optional=True),
            _typed(raw, "task", str, where),
            tuple(right) if right is not None else None,
        )
    return SimCase(
        _typed(raw, "seed", int, where),
        _pair(_get(raw, "truth", where), "truth", where),
        _typed(raw, "reason", str, where),
        _typed(raw, "wall_s", float, where),
        _typed(raw, "sim_s", float, where),
        _phases(_get(raw, "phases_wall_s", where), where),
        _typed(raw, "tool_built", str, where, optional=True),
        choice,
    )


def read_cases(
    raw: Sequence[object], where: str, simulated: bool | None = None
) -> tuple[CaseRecord, ...]:
    """Read a results file's ``cases`` list.

    Args:
        raw: The parsed list.
        where: The file, for messages (``out.json: cases[3]: missing field 'success'``).
        simulated: Which benchmark's cases are required (see :meth:`CaseRecord.from_json`).

    Raises:
        CaseRecordError: A malformed case, naming its index and field.
    """
    return tuple(
        CaseRecord.from_json(c, f"{where}: cases[{i}]", simulated) for i, c in enumerate(raw)
    )


def configs_of(cases: Sequence[CaseRecord]) -> tuple[str, ...]:
    """Return the cases' configs in first-seen order."""
    return tuple(dict.fromkeys(c.config for c in cases))


TABLE3_TITLE = "Table 3: successes with trusted sensors vs escalated to shape only"
"""Table 3's title, wherever it is shown."""


def table3(
    cases: Sequence[CaseRecord], configs: Sequence[str], uses_trust: Callable[[str], bool]
) -> tuple[list[str], list[list[str]]]:
    """Return Table 3: per tool and config, successes with trusted sensors and in all.

    Args:
        cases: The case records.
        configs: The columns' configs, in order.
        uses_trust: Whether a config plans with the feature score (so has sensor trust to
            drop); the others show ``-`` as trusted.

    Returns:
        The header and the rows (one per tool, sorted, then ``**all**``), ``trusted/n`` and
        ``solved/n`` cells, ``-`` where a config has no case of the tool.
    """
    head = ["tool"]
    for name in configs:
        head += [f"{name} trusted", f"{name} escalated"]
    rows = []
    for tool in [*sorted({c.tool for c in cases}), "**all**"]:
        cells = [tool]
        for name in configs:
            group = [c for c in cases if c.config == name and tool in (c.tool, "**all**")]
            if not group:
                cells += ["-", "-"]
                continue
            trusted = sum(c.trusted_success for c in group)
            solved = sum(c.success for c in group)
            n = len(group)
            cells += [f"{trusted}/{n}" if uses_trust(name) else "-", f"{solved}/{n}"]
        rows.append(cells)
    return head, rows
