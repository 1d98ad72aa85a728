"""A proposed construction (tool, action part, handle, trust, phi) and how an attempt at it ended.

The planner proposes a :class:`Construction` with every plan that builds a tool; the executive
carries the same value through its current plan, the operator's proposal and the attempt
record, and both benchmarks write its fields into their case records. :class:`Outcome` names
how a construction attempt ended, and :func:`trust_words` is the one wording of the trust flag
for people.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

JOIN_PREFIX = "join-"
"""Construction operators are named ``join-<tool>``."""

TRUSTED_WORDS = "trusted sensors"
"""How a trusted construction (feature score with material and attachability) is described."""

UNTRUSTED_WORDS = "sensors not trusted (shape only)"
"""How an escalated construction (scored by shape alone) is described (as ``replay`` always has,
so stored traces replay with the same text)."""


def trust_words(trust: bool) -> str:
    """Return the trust flag in words: :data:`TRUSTED_WORDS` or :data:`UNTRUSTED_WORDS`."""
    return TRUSTED_WORDS if trust else UNTRUSTED_WORDS


class Outcome(StrEnum):
    """How a construction attempt ended (the value is the name stored in traces and results)."""

    SUCCESS = "success"
    ATTACH_FAILED = "attach_failed"
    USE_FAILED = "use_failed"
    VETOED = "vetoed"


def _check_name(value: object, field: str) -> None:
    """Raise ValueError unless ``value`` is an object name: a non-empty string without spaces."""
    if not isinstance(value, str) or not value or value.split() != [value]:
        raise ValueError(f"{field}: expected an object name without spaces, got {value!r}")


@dataclass(frozen=True)
class Construction:
    """One construction the planner proposes: a tool built from two real objects.

    Attributes:
        tool: The tool-use action the tool is built for, e.g. ``"flip"``.
        action_part: The real object that does the work.
        handle: The real object the arm holds.
        trust: Whether the sensors were trusted when it was proposed (false after escalation:
            ranked by shape score only).
        phi: The score it was ranked by (phi when trusted, the shape score when not), or None
            when the search used no feature score.
    """

    tool: str
    action_part: str
    handle: str
    trust: bool
    phi: float | None

    def __post_init__(self) -> None:
        """Check the names, the trust flag and the score.

        Raises:
            ValueError: An empty tool, a name that is not one word, a trust that is not a bool,
                or a score that is not a finite number or None.
        """
        if not isinstance(self.tool, str) or not self.tool:
            raise ValueError(f"tool: expected a non-empty string, got {self.tool!r}")
        _check_name(self.action_part, "action_part")
        _check_name(self.handle, "handle")
        if not isinstance(self.trust, bool):
            raise ValueError(f"trust: expected a bool, got {self.trust!r}")
        if self.phi is not None and (
            isinstance(self.phi, bool)
            or not isinstance(self.phi, int | float)
            or not math.isfinite(self.phi)
        ):
            raise ValueError(f"phi: expected a finite number or None, got {self.phi!r}")

    @property
    def pair(self) -> tuple[str, str]:
        """``(action_part, handle)``."""
        return self.action_part, self.handle

    @property
    def label(self) -> str:
        """The construction as a PDDL step with real names, e.g. ``(join-flip plate tongs)``."""
        return f"({JOIN_PREFIX}{self.tool} {self.action_part} {self.handle})"

    def describe_score(self) -> str:
        """Return the score and the trust in words, e.g. ``phi 0.812, trusted sensors``."""
        score = "no feature score" if self.phi is None else f"phi {self.phi:.3f}"
        return f"{score}, {trust_words(self.trust)}"
