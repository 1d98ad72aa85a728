"""Operators: proposals and decisions, the auto-approver, scripts and the console prompt."""

from __future__ import annotations

import io
import signal
from pathlib import Path

import pytest
from rich.console import Console

from toolsmith.executive.errors import ExecutiveError, OperatorScriptError
from toolsmith.executive.operator import (
    ABORT,
    APPROVE,
    VETO,
    AutoApprove,
    Decision,
    InteractiveOperator,
    Operator,
    Proposal,
    ScriptedOperator,
)
from toolsmith.planner.construction import Construction


def proposal(n: int = 1, phi: float | None = 0.8125) -> Proposal:
    return Proposal(n, Construction("spatula", "metal_plate", "wood_stick", True, phi))


def test_proposal_describes_itself() -> None:
    assert proposal().describe() == (
        "attempt 1: build the spatula from action part metal_plate and handle wood_stick "
        "(phi 0.812, trusted sensors)"
    )
    untrusted = Proposal(2, Construction("hammer", "a", "b", False, None))
    assert untrusted.describe().endswith("(no feature score, sensors not trusted (shape only))")


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"n": 0}, "n: expected an attempt number from 1, got 0"),
        ({"n": True}, "n: expected an attempt number"),
        ({"construction": ("a", "b")}, r"construction: expected a Construction, got \('a', 'b'\)"),
    ],
)
def test_a_bad_proposal_says_which_field(fields: dict[str, object], message: str) -> None:
    base: dict[str, object] = {
        "n": 1,
        "construction": Construction("spatula", "a", "b", True, 0.5),
    }
    with pytest.raises(ValueError, match=message):
        Proposal(**{**base, **fields})  # type: ignore[arg-type]


def test_decisions_are_validated() -> None:
    assert Decision("edit", "a", "b").handle == "b"
    with pytest.raises(ValueError, match="edit: handle: expected an object name"):
        Decision("edit", "a")
    with pytest.raises(ValueError, match="veto: only edit takes an action part and a handle"):
        Decision("veto", "a", "b")
    with pytest.raises(ValueError, match="verdict: expected one of approve, veto, edit, abort"):
        Decision("maybe")  # type: ignore[arg-type]


def test_auto_approve_approves_and_never_aborts() -> None:
    operator: Operator = AutoApprove()
    assert operator.review(proposal()) == APPROVE
    assert operator.abort_requested() is False


SCRIPT = """\
# the first construction is wrong, the second is edited
veto
edit spoon_head  broom_stick   # tolerant of extra spaces

approve
"""


def test_a_script_gives_its_decisions_in_order_then_approves(tmp_path: Path) -> None:
    path = tmp_path / "ops.txt"
    path.write_text(SCRIPT)
    operator = ScriptedOperator.from_file(path)
    answers = [operator.review(proposal(n)) for n in range(1, 5)]
    assert answers == [VETO, Decision("edit", "spoon_head", "broom_stick"), APPROVE, APPROVE]
    assert [p.n for p, _ in operator.reviews] == [1, 2, 3, 4]
    assert operator.abort_requested() is False


def test_otherwise_sets_the_answer_after_the_script() -> None:
    operator = ScriptedOperator.from_text("otherwise veto\napprove\n")
    assert [operator.review(proposal(n)).verdict for n in (1, 2, 3)] == ["approve", "veto", "veto"]


def test_abort_stays_in_force() -> None:
    operator = ScriptedOperator.from_text("abort\napprove\n")
    assert operator.abort_requested() is False
    assert operator.review(proposal(1)) == ABORT
    assert operator.abort_requested() is True
    assert operator.review(proposal(2)) == ABORT


def test_abort_after_at_the_top_counts_polls_from_the_start() -> None:
    operator = ScriptedOperator.from_text("abort-after 2\n")
    assert [operator.abort_requested() for _ in range(4)] == [False, False, True, True]
    assert operator.review(proposal()) == ABORT


def test_abort_after_a_decision_counts_from_that_decision() -> None:
    operator = ScriptedOperator.from_text("approve\nabort-after 1\napprove\n")
    assert [operator.abort_requested() for _ in range(3)] == [False, False, False]
    assert operator.review(proposal(1)) == APPROVE
    assert [operator.abort_requested() for _ in range(3)] == [False, True, True]


def test_abort_after_zero_aborts_at_the_next_poll() -> None:
    operator = ScriptedOperator.from_text("approve\nabort-after 0\n")
    operator.review(proposal())
    assert operator.abort_requested() is True


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("approve\n\naprove\n", r"ops\.txt:3: unknown decision 'aprove' \(expected approve, "),
        ("edit spoon\n", r"ops\.txt:1: expected 'edit ACTION_PART HANDLE', got 'edit spoon'"),
        ("veto now\n", r"ops\.txt:1: veto takes nothing, got 'now'"),
        ("abort-after soon\n", r"ops\.txt:1: expected 'abort-after N' with N a whole number"),
        ("abort-after -1\n", r"ops\.txt:1: expected 'abort-after N'"),
        ("otherwise edit a b\n", r"ops\.txt:1: expected 'otherwise approve\|veto\|abort'"),
        ("otherwise veto\n# x\notherwise abort\n", r"ops\.txt:3: a second 'otherwise' \(the fir"),
    ],
)
def test_a_bad_script_line_names_file_and_line(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "ops.txt"
    path.write_text(text)
    with pytest.raises(OperatorScriptError, match=message) as info:
        ScriptedOperator.from_file(path)
    assert isinstance(info.value, ExecutiveError)


def test_a_missing_script_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(OperatorScriptError, match=r"none\.txt: cannot read the operator script"):
        ScriptedOperator.from_file(tmp_path / "none.txt")


def prompt_operator(answers: str) -> tuple[InteractiveOperator, io.StringIO]:
    shown = io.StringIO()
    console = Console(file=shown, width=200, color_system=None)
    return InteractiveOperator(console, io.StringIO(answers)), shown


def test_the_prompt_asks_until_a_valid_answer() -> None:
    operator, shown = prompt_operator("maybe\n\nv\na\n")
    assert operator.review(proposal(1)) == VETO
    assert operator.review(proposal(2)) == APPROVE
    text = shown.getvalue()
    assert "attempt 1: build the spatula from action part metal_plate" in text
    assert text.count("Is this plan correct? [a]pprove/[v]eto/[e]dit/[q]uit") == 4
    assert text.count("please answer a (approve), v (veto), e (edit) or q (quit)") == 2
    assert operator.abort_requested() is False


def test_the_prompt_edits_inline_or_by_questions() -> None:
    operator, shown = prompt_operator("e spoon broom\nedit\n\nhammer_head\nE\n\n\n")
    assert operator.review(proposal(1)) == Decision("edit", "spoon", "broom")
    assert operator.review(proposal(2)) == Decision("edit", "metal_plate", "hammer_head")
    assert operator.review(proposal(3)) == APPROVE  # both kept: the proposal as it was
    assert "action part [metal_plate]: " in shown.getvalue()


def test_quit_and_end_of_input_abort() -> None:
    operator, _ = prompt_operator("q\n")
    assert operator.review(proposal()) == ABORT
    assert operator.abort_requested() is True
    assert operator.review(proposal(2)) == ABORT
    ended, shown = prompt_operator("e\n")
    assert ended.review(proposal()) == ABORT
    assert "end of input: aborting the run" in shown.getvalue()


class InterruptedStream:
    def readline(self) -> str:
        raise KeyboardInterrupt


def test_ctrl_c_at_the_prompt_aborts_without_a_traceback() -> None:
    shown = io.StringIO()
    operator = InteractiveOperator(Console(file=shown, color_system=None), InterruptedStream())
    assert operator.review(proposal()) == ABORT
    assert operator.abort_requested() is True
    assert "interrupted: aborting the run" in shown.getvalue()


def test_ctrl_c_between_prompts_requests_an_abort_and_a_second_interrupts() -> None:
    before = signal.getsignal(signal.SIGINT)
    operator, shown = prompt_operator("")
    with operator:
        signal.raise_signal(signal.SIGINT)
        assert operator.abort_requested() is True
        assert "abort requested: stopping smoothly" in shown.getvalue()
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is before


def test_a_script_with_a_bad_byte_names_the_file_and_byte_offset(tmp_path: Path) -> None:
    path = tmp_path / "script.txt"
    path.write_bytes(b"accept\n\xffreject\n")
    with pytest.raises(
        OperatorScriptError, match=r"script\.txt: not UTF-8 text: byte 0xff at byte offset 7"
    ):
        ScriptedOperator.from_file(path)
