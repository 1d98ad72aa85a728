"""The operator: a person (or a script) who approves, vetoes or edits each proposed construction.

Before the arm joins two objects, the runner shows the operator a :class:`Proposal` and acts on
the :class:`Decision`: ``approve`` builds it, ``veto`` rejects the pair (recorded as a ``vetoed``
attempt, and the planner replans without it), ``edit`` builds the operator's pair instead, and
``abort`` stops the run. Between proposals the runner polls :meth:`Operator.abort_requested`
(once a tick) and stops motion smoothly when it turns true.

Three operators: :class:`AutoApprove` (no operator), :class:`ScriptedOperator` (decisions from a
file, for tests and scripts; format in its docstring) and :class:`InteractiveOperator` (rich
prompts on the console; Ctrl-C is an abort request, not a traceback).
"""

from __future__ import annotations

import logging
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Literal, Protocol, get_args

from rich.console import Console
from rich.markup import escape

from toolsmith.executive.errors import OperatorScriptError
from toolsmith.planner.construction import Construction
from toolsmith.worlds.errors import FileAccessError
from toolsmith.worlds.files import decode_text

logger = logging.getLogger(__name__)

Verdict = Literal["approve", "veto", "edit", "abort"]
VERDICTS: tuple[str, ...] = get_args(Verdict)


def _check_name(value: object, field: str) -> None:
    """Raise ValueError unless ``value`` is an object name: a non-empty string without spaces."""
    if not isinstance(value, str) or not value or value.split() != [value]:
        raise ValueError(f"{field}: expected an object name without spaces, got {value!r}")


@dataclass(frozen=True)
class Proposal:
    """A construction the planner proposes, shown to the operator before the arm acts.

    Attributes:
        n: the attempt's number, from 1.
        construction: the tool, action part and handle, with the trust and score it was
            proposed with.
    """

    n: int
    construction: Construction

    def __post_init__(self) -> None:
        if isinstance(self.n, bool) or not isinstance(self.n, int) or self.n < 1:
            raise ValueError(f"n: expected an attempt number from 1, got {self.n!r}")
        if not isinstance(self.construction, Construction):
            raise ValueError(f"construction: expected a Construction, got {self.construction!r}")

    def describe(self) -> str:
        """Return one line: the attempt, the pair, the score and the trust."""
        built = self.construction
        return (
            f"attempt {self.n}: build the {built.tool} from action part {built.action_part} "
            f"and handle {built.handle} ({built.describe_score()})"
        )


@dataclass(frozen=True)
class Decision:
    """The operator's answer to a :class:`Proposal`.

    Attributes:
        verdict: ``approve``, ``veto``, ``edit`` or ``abort``.
        action_part: with ``edit`` only: the action part to build instead.
        handle: with ``edit`` only: the handle to build instead.
    """

    verdict: Verdict
    action_part: str | None = None
    handle: str | None = None

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(
                f"verdict: expected one of {', '.join(VERDICTS)}, got {self.verdict!r}"
            )
        if self.verdict == "edit":
            _check_name(self.action_part, "edit: action_part")
            _check_name(self.handle, "edit: handle")
        elif self.action_part is not None or self.handle is not None:
            raise ValueError(f"{self.verdict}: only edit takes an action part and a handle")


APPROVE = Decision("approve")
VETO = Decision("veto")
ABORT = Decision("abort")
PLAIN_DECISIONS = {"approve": APPROVE, "veto": VETO, "abort": ABORT}
"""The decisions that take no object names, by verdict."""


class Operator(Protocol):
    """Reviews each proposed construction and may ask to abort at any moment."""

    def review(self, proposal: Proposal) -> Decision:
        """Return the decision on a proposed construction."""

    def abort_requested(self) -> bool:
        """Return whether the run should stop now (polled once a tick)."""


class AutoApprove:
    """The absent operator: approves every construction and never aborts."""

    def review(self, proposal: Proposal) -> Decision:
        """Approve."""
        return APPROVE

    def abort_requested(self) -> bool:
        """Never abort."""
        return False


@dataclass(frozen=True)
class AbortAfter:
    """A script directive: ``abort_requested`` turns true after ``polls`` more polls.

    Attributes:
        polls: how many polls still answer false (0: the next poll answers true).
        line: the script line it came from.
    """

    polls: int
    line: int = 0


ScriptStep = Decision | AbortAfter


class ScriptedOperator:
    """An operator that reads its decisions from a script, for tests and unattended runs.

    The script is line-oriented; ``#`` starts a comment and blank lines are skipped. Each
    proposal takes the next decision line:

    - ``approve``, ``veto``, ``abort``;
    - ``edit ACTION_PART HANDLE``: build this pair instead.

    Two directives:

    - ``abort-after N``: ``abort_requested()`` answers false N more times, then true (the runner
      polls once a tick, so this aborts N ticks later, in the middle of motion if the arm moves).
      Directives at the top take effect at once; one after a decision line takes effect when
      that decision is given. A later ``abort-after`` replaces an earlier one.
    - ``otherwise approve|veto|abort`` (at most once, anywhere): the decision for every proposal
      after the script runs out. Without it the rest are approved.

    Once an ``abort`` decision is given or an abort is requested, every later review answers
    ``abort`` and ``abort_requested()`` stays true.

    Args:
        steps: the decisions and directives, in order.
        otherwise: the decision once the steps run out.
        source: where the steps came from, for log messages.
    """

    def __init__(
        self,
        steps: Sequence[ScriptStep],
        otherwise: Decision = APPROVE,
        source: str = "<script>",
    ) -> None:
        if otherwise.verdict == "edit":
            raise ValueError("otherwise: expected approve, veto or abort, got edit")
        self.source = source
        self.otherwise = otherwise
        self.reviews: list[tuple[Proposal, Decision]] = []
        self._steps = tuple(steps)
        self._next = 0
        self._polls_left: int | None = None
        self._aborted = False
        self._arm_directives()

    @classmethod
    def from_file(cls, path: Path) -> ScriptedOperator:
        """Read a script file (format in the class docstring).

        Raises:
            OperatorScriptError: when the file cannot be read or a line is malformed (file and
                line named).
        """
        try:
            text = decode_text(Path(path).read_bytes(), str(path))
        except OSError as exc:
            raise OperatorScriptError(f"{path}: cannot read the operator script: {exc}") from exc
        except FileAccessError as exc:
            raise OperatorScriptError(str(exc)) from None
        return cls.from_text(text, str(path))

    @classmethod
    def from_text(cls, text: str, source: str = "<script>") -> ScriptedOperator:
        """Parse a script's text; ``source`` names it in error messages.

        Raises:
            OperatorScriptError: on a malformed line (``source:line: what was expected``).
        """
        steps: list[ScriptStep] = []
        otherwise: tuple[Decision, int] | None = None
        for number, raw in enumerate(text.splitlines(), start=1):
            words = raw.split("#", 1)[0].split()
            if not words:
                continue
            where = f"{source}:{number}"
            if words[0] == "otherwise":
                if otherwise is not None:
                    raise OperatorScriptError(
                        f"{where}: a second 'otherwise' (the first is on line {otherwise[1]})"
                    )
                otherwise = (_parse_otherwise(words, where), number)
            else:
                steps.append(_parse_step(words, where, number))
        return cls(steps, otherwise[0] if otherwise else APPROVE, source)

    def review(self, proposal: Proposal) -> Decision:
        """Return the script's next decision (or ``otherwise`` once it has run out)."""
        if self._aborted:
            decision = ABORT
        elif self._next < len(self._steps):
            step = self._steps[self._next]
            assert isinstance(step, Decision)  # _arm_directives stops at each Decision
            decision = step
            self._next += 1
            self._arm_directives()
        else:
            logger.info("%s: script ran out; answering %s", self.source, self.otherwise.verdict)
            decision = self.otherwise
        if decision.verdict == "abort":
            self._aborted = True
        self.reviews.append((proposal, decision))
        return decision

    def abort_requested(self) -> bool:
        """Return true once the script aborted or an ``abort-after`` count ran down."""
        if not self._aborted and self._polls_left is not None:
            if self._polls_left == 0:
                logger.info("%s: abort-after ran down; requesting an abort", self.source)
                self._aborted = True
            else:
                self._polls_left -= 1
        return self._aborted

    def _arm_directives(self) -> None:
        """Take the directives up to the next decision into effect."""
        while self._next < len(self._steps):
            step = self._steps[self._next]
            if not isinstance(step, AbortAfter):
                return
            self._polls_left = step.polls
            self._next += 1


SCRIPT_LINES = (
    "approve, veto, abort, edit ACTION_PART HANDLE, abort-after N or otherwise approve|veto|abort"
)


def _parse_step(words: list[str], where: str, number: int) -> ScriptStep:
    """Parse one decision or ``abort-after`` line (``words`` is the line split on spaces)."""
    keyword, rest = words[0], words[1:]
    if keyword in PLAIN_DECISIONS:
        if rest:
            raise OperatorScriptError(f"{where}: {keyword} takes nothing, got {' '.join(rest)!r}")
        return PLAIN_DECISIONS[keyword]
    if keyword == "edit":
        if len(rest) != 2:
            raise OperatorScriptError(
                f"{where}: expected 'edit ACTION_PART HANDLE', got {' '.join(words)!r}"
            )
        return Decision("edit", rest[0], rest[1])
    if keyword == "abort-after":
        if len(rest) != 1 or not rest[0].isdigit():
            raise OperatorScriptError(
                f"{where}: expected 'abort-after N' with N a whole number of polls (ticks), "
                f"got {' '.join(words)!r}"
            )
        return AbortAfter(int(rest[0]), number)
    raise OperatorScriptError(f"{where}: unknown decision {keyword!r} (expected {SCRIPT_LINES})")


def _parse_otherwise(words: list[str], where: str) -> Decision:
    """Parse an ``otherwise VERDICT`` line."""
    if len(words) != 2 or words[1] not in PLAIN_DECISIONS:
        raise OperatorScriptError(
            f"{where}: expected 'otherwise approve|veto|abort', got {' '.join(words)!r}"
        )
    return PLAIN_DECISIONS[words[1]]


class LineSource(Protocol):
    """Where the interactive operator reads answers: stdin, a file, a ``StringIO``."""

    def readline(self) -> str:
        """Return the next line with its newline, or ``""`` at the end of input."""


SignalHandler = Callable[[int, FrameType | None], object] | int
"""What ``signal.signal`` takes: a function or ``SIG_DFL`` / ``SIG_IGN``."""

PROMPT = "Is this plan correct? [a]pprove/[v]eto/[e]dit/[q]uit "
ANSWERS: dict[str, Verdict] = {
    "a": "approve",
    "approve": "approve",
    "y": "approve",
    "yes": "approve",
    "v": "veto",
    "veto": "veto",
    "n": "veto",
    "no": "veto",
    "e": "edit",
    "edit": "edit",
    "q": "abort",
    "quit": "abort",
    "abort": "abort",
}
"""What the operator may type at the prompt -> the verdict."""


class InteractiveOperator:
    """Asks a person on the console: "Is this plan correct? [a]pprove/[v]eto/[e]dit/[q]uit".

    ``e`` asks for the action part and the handle (Enter keeps the proposed one); ``e A H``
    edits at once. At the prompt, Ctrl-C and the end of input abort. Used as a context manager
    (in the main thread) it also turns a Ctrl-C *between* prompts into an abort request that the
    runner sees through :meth:`abort_requested`, so motion stops smoothly; a second Ctrl-C
    interrupts at once. The runner should stop any live display before calling :meth:`review`.

    Args:
        console: where prompts are printed (default: a rich console on stdout).
        stream: where answers are read from: anything with ``readline()`` (default: stdin).
    """

    def __init__(self, console: Console | None = None, stream: LineSource | None = None) -> None:
        self.console = console if console is not None else Console()
        self.stream: LineSource = stream if stream is not None else sys.stdin
        self._abort = False
        self._prompting = False
        self._installed = False
        self._previous_handler: SignalHandler = signal.SIG_DFL

    def review(self, proposal: Proposal) -> Decision:
        """Show the proposal and ask until a valid answer comes; abort on Ctrl-C or end of input."""
        if self._abort:
            return ABORT
        self.console.print(escape(proposal.describe()))
        self._prompting = True
        try:
            decision = self._ask(proposal)
        except KeyboardInterrupt:
            self.console.print("\ninterrupted: aborting the run")
            decision = ABORT
        finally:
            self._prompting = False
        if decision.verdict == "abort":
            self._abort = True
        return decision

    def request_abort(self) -> None:
        """Ask the run to stop (what Ctrl-C does between prompts)."""
        self._abort = True

    def abort_requested(self) -> bool:
        """Return whether the person quit, pressed Ctrl-C or the input ended."""
        return self._abort

    def __enter__(self) -> InteractiveOperator:
        if threading.current_thread() is threading.main_thread():
            previous = signal.signal(signal.SIGINT, self._on_interrupt)
            # None: a handler not installed from Python; the default is the closest to restore.
            self._previous_handler = signal.SIG_DFL if previous is None else previous
            self._installed = True
        return self

    def __exit__(self, *exc_info: object) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._previous_handler)
            self._installed = False

    def _on_interrupt(self, signum: int, frame: FrameType | None) -> None:
        """Ctrl-C: at a prompt or the second time, interrupt; otherwise request an abort."""
        if self._prompting or self._abort:
            raise KeyboardInterrupt
        self._abort = True
        self.console.print("\nabort requested: stopping smoothly (Ctrl-C again to interrupt)")

    def _ask(self, proposal: Proposal) -> Decision:
        """Prompt until the answer is one of :data:`ANSWERS`."""
        while True:
            answer = self._read(PROMPT)
            if answer is None:
                self.console.print("\nend of input: aborting the run")
                return ABORT
            words = answer.split()
            verdict = ANSWERS.get(words[0].lower()) if words else None
            if verdict == "edit" and len(words) == 3:
                return Decision("edit", words[1], words[2])
            if verdict == "edit" and len(words) == 1:
                return self._edit(proposal)
            if verdict is not None and verdict != "edit" and len(words) == 1:
                return PLAIN_DECISIONS[verdict]
            self.console.print("please answer a (approve), v (veto), e (edit) or q (quit)")

    def _edit(self, proposal: Proposal) -> Decision:
        """Ask for the pair to build instead; Enter keeps the proposed object."""
        names: list[str] = []
        for role, proposed in zip(
            ("action part", "handle"), proposal.construction.pair, strict=True
        ):
            while True:
                answer = self._read(f"{role} [{proposed}]: ")
                if answer is None:
                    self.console.print("\nend of input: aborting the run")
                    return ABORT
                words = answer.split()
                if len(words) <= 1:
                    names.append(words[0] if words else proposed)
                    break
                self.console.print(f"one object name, please (got {answer.strip()!r})")
        if tuple(names) == proposal.construction.pair:
            return APPROVE
        return Decision("edit", names[0], names[1])

    def _read(self, prompt: str) -> str | None:
        """Print the prompt and read one line; None at the end of input."""
        self.console.print(escape(prompt), end="")
        line = self.stream.readline()
        return line if line else None
