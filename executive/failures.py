"""Why a construction attempt failed, and whether trying it again could help.

Every failed attempt gets a *cause* (:data:`CAUSES`, from the failing skill's reason) and a
*kind* (:data:`KINDS`):

- ``rule``: an instant check of what the robot is given (no magnet on X, no tip, no jaws);
  nothing moved and nothing would change on a second try.
- ``construction``: the pair itself does not do the job: the part does not fit the jaws, the tip
  does not pierce it, the magnets do not meet, the join broke under the use's forces (the tool
  came apart), the part slid out of the jaws, or the use measurement fell short.
- ``execution``: the arm did not carry out a motion the pair may well allow: no inverse
  kinematics, a collision on the way, an unreachable pose, no room to swing, a move that did
  not settle, a skill that timed out, fingers that found no grip on the handle; or the aim was
  off: the tip or the jaws missed the part where perception placed it, or the executive had no
  estimate of an object to aim at (not found, out of view, a fit too poor to act on). A real robot
  tries again another way before it gives up on the pair (:mod:`executive.behaviours.repair`
  recovers from these, up to ``ExecutiveSettings.recoveries`` times).

Where this departs from issue 18's words: a part that slid, slipped or dropped out of the jaws
or off a magnet is counted with the join (construction), since the skills say so only once the
join carries a load; the skills never report a handle slipping in the fingers while carrying,
nor a part knocked over, so neither is told apart yet. A symbolic step whose preconditions no
longer hold is classified as the use (construction).
- ``vetoed``: the operator refused the pair.

The skills say what happened in words (``SkillResult.reason``); the patterns here read them.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from toolsmith.planner.construction import Outcome

CAUSES = ("precheck", "reach", "grasp", "use_short", "vetoed")
"""Why a trial failed: an instant check before any motion (no magnet, no jaws, a part that does
not fit them), the arm (no reach, no inverse kinematics, a collision, a move that did not
settle), the grasp (the part slipped, the join did not hold or broke), or the use measurement
falling short of its threshold; or the operator's veto."""

KINDS = ("rule", "construction", "execution", "vetoed")
"""What a failure says about the pair (see the module docstring)."""

_REACH = re.compile(r"collides|unreachable|cannot descend|cannot reach|did not settle|"
                    r"no collision-free|inverse kinematics|no ik\b|out of reach|"
                    r"execution failed", re.IGNORECASE)  # fmt: skip
_PRECHECK = re.compile(
    r"no magnet on|has no tip|has no jaws|does not fit the jaws|too small for the jaws|"
    r"not pierceable|cannot pierce",
    re.IGNORECASE,
)
_RULE = re.compile(r"no magnet on|has no tip|has no jaws", re.IGNORECASE)
_BROKE = re.compile(r"came apart|\bslid\b|slipped|broke|dropped|\blost\b", re.IGNORECASE)
"""Words of a join that did not hold (whole words: "sliding under the egg" is a use's phase)."""
_AIM = re.compile(r"\bmissed\b|is not perceived", re.IGNORECASE)
"""Words of a skill that aimed where perception said the part was and found it was not there
(the tip or the jaws beside it), or had no estimate to aim at: a look again may mend it."""
_MOTION = re.compile(
    r"infeasible under the joint limits|no room to swing|no joint motion|no grip on|timed out",
    re.IGNORECASE,
)
"""Motions the arm could not make that :data:`_REACH` does not name (the hammer's swing, the
fingers' grip on the handle, a skill cancelled for time)."""


def failure_cause(outcome: Outcome, reason: str, sim_seconds: float) -> str | None:
    """Return why a trial failed, one of :data:`CAUSES`, or None when it succeeded.

    Args:
        outcome: The trial's outcome.
        reason: The failing skill's reason (the join's, or the use's after a join held).
        sim_seconds: Simulated time the trial ran: none means a check before any motion
            (the executive's attempts give their reason only; its wording tells a check).
    """
    if outcome is Outcome.SUCCESS:
        return None
    if outcome is Outcome.VETOED:
        return "vetoed"
    if outcome is Outcome.ATTACH_FAILED and _PRECHECK.search(reason):
        return "precheck"
    if _REACH.search(reason):
        return "reach"
    if outcome is Outcome.ATTACH_FAILED and sim_seconds <= 0.0:
        return "precheck"  # failed before any motion, in words the patterns do not know
    if outcome is Outcome.ATTACH_FAILED or _BROKE.search(reason):
        return "grasp"
    return "use_short"


@dataclass(frozen=True)
class FailureClass:
    """A failed attempt's cause and kind.

    Attributes:
        cause: One of :data:`CAUSES`.
        kind: One of :data:`KINDS`.
    """

    cause: str
    kind: str

    def __post_init__(self) -> None:
        """Check both names.

        Raises:
            ValueError: A cause or kind that is not known.
        """
        if self.cause not in CAUSES:
            raise ValueError(f"failure cause {self.cause!r} (known: {', '.join(CAUSES)})")
        if self.kind not in KINDS:
            raise ValueError(f"failure kind {self.kind!r} (known: {', '.join(KINDS)})")

    @property
    def execution(self) -> bool:
        """Whether the arm, not the pair, failed: trying again another way may work."""
        return self.kind == "execution"


def classify(outcome: Outcome, reason: str) -> FailureClass:
    """Return the cause and kind of a failed attempt.

    Args:
        outcome: How it ended (not :attr:`Outcome.SUCCESS`).
        reason: The failing skill's reason.

    Raises:
        ValueError: The attempt succeeded.
    """
    cause = failure_cause(outcome, reason, float("inf"))
    if cause is None:
        raise ValueError("classify: the attempt succeeded")
    if cause == "vetoed":
        return FailureClass(cause, "vetoed")
    if cause == "precheck":
        return FailureClass(cause, "rule" if _RULE.search(reason) else "construction")
    if cause == "reach" or (not _BROKE.search(reason) and _MOTION.search(reason)):
        return FailureClass(cause, "execution")
    if _AIM.search(reason):
        return FailureClass(cause, "execution")
    return FailureClass(cause, "construction")
