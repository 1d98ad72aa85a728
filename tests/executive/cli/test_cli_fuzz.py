"""Fuzzing ``toolsmith plan`` with truncated and mutated real tasks: it never crashes."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from toolsmith.executive.cli.main import main
from toolsmith.planner.feature_score import TOOLS

TOKEN = re.compile(r"[()]|[^\s()]+")
NAME = re.compile(r"(?<![\w\-?:])[A-Za-z][\w\-]*")
ALPHABET = "()?-:; \n\tabcxyz019=é\x00"


@pytest.fixture(scope="module")
def real_texts(real_task_files: dict[str, tuple[Path, Path]]) -> dict[str, tuple[str, str]]:
    return {
        tool: (domain.read_text(encoding="utf-8"), problem.read_text(encoding="utf-8"))
        for tool, (domain, problem) in real_task_files.items()
    }


def _splice(text: str, start: int, end: int, new: str) -> str:
    return text[:start] + new + text[end:]


@st.composite
def mutated(draw: st.DrawFn, text: str) -> str:
    """Return ``text`` with one to three random edits (or truncated at a random point)."""
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(
            st.sampled_from(
                ["truncate", "char", "token", "paren", "rename", "rename-one", "swap-names"]
            )
        )
        if not text:
            break
        if kind == "truncate":
            text = text[: draw(st.integers(0, len(text)))]
        elif kind == "char":
            i = draw(st.integers(0, len(text) - 1))
            how = draw(st.sampled_from(["delete", "duplicate", "replace"]))
            new = {"delete": "", "duplicate": text[i] * 2}.get(how) or draw(
                st.sampled_from(ALPHABET)
            )
            text = _splice(text, i, i + 1, new)
        elif kind == "token":
            tokens = list(TOKEN.finditer(text))
            if not tokens:
                continue
            token = draw(st.sampled_from(tokens))
            how = draw(st.sampled_from(["delete", "duplicate", "replace"]))
            if how == "delete":
                new = ""
            elif how == "duplicate":
                new = token.group() + " " + token.group()
            else:
                new = draw(st.sampled_from(tokens)).group()
            text = _splice(text, token.start(), token.end(), new)
        elif kind == "paren":
            parens = [m.start() for m in re.finditer(r"[()]", text)]
            if not parens:
                continue
            i = draw(st.sampled_from(parens))
            text = _splice(text, i, i + 1, "(" if text[i] == ")" else ")")
        else:
            names = sorted({m.group() for m in NAME.finditer(text)})
            if len(names) < 2:
                continue
            old = draw(st.sampled_from(names))
            if kind == "rename":
                new_name = draw(st.sampled_from([old + "x", "obj99", "new-name", *names]))
                text = re.sub(rf"(?<![\w\-?]){re.escape(old)}(?![\w\-])", new_name, text)
            elif kind == "rename-one":
                uses = list(re.finditer(rf"(?<![\w\-?]){re.escape(old)}(?![\w\-])", text))
                use = draw(st.sampled_from(uses))
                text = _splice(text, use.start(), use.end(), old + "x")
            else:
                other = draw(st.sampled_from(names))
                text = re.sub(
                    rf"(?<![\w\-?])({re.escape(old)}|{re.escape(other)})(?![\w\-])",
                    lambda m, a=old, b=other: b if m.group() == a else a,
                    text,
                )
    return text


@settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=st.data())
def test_plan_never_crashes_on_mutated_real_tasks(
    data: st.DataObject,
    real_texts: dict[str, tuple[str, str]],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    tool = data.draw(st.sampled_from(TOOLS), label="tool")
    domain_text, problem_text = real_texts[tool]
    which = data.draw(st.sampled_from(["domain", "problem", "both"]), label="which")
    if which in ("domain", "both"):
        domain_text = data.draw(mutated(domain_text), label="domain")
    if which in ("problem", "both"):
        problem_text = data.draw(mutated(problem_text), label="problem")
    domain = tmp_path / "domain.pddl"
    problem = tmp_path / "task01.pddl"
    domain.write_text(domain_text, encoding="utf-8")
    problem.write_text(problem_text, encoding="utf-8")
    capsys.readouterr()
    code = main(["plan", str(domain), str(problem), "--time-limit", "2"])
    _, err = capsys.readouterr()
    assert code in (0, 1, 2)
    assert "Traceback" not in err
    if code == 2:
        lines = err.splitlines()
        assert len(lines) == 1, err
        assert lines[0].startswith("toolsmith: error: ")
    else:
        assert "toolsmith: error" not in err


def test_unmutated_real_tasks_plan(
    real_texts: dict[str, tuple[str, str]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    domain_text, problem_text = real_texts["flip"]
    domain = tmp_path / "domain.pddl"
    problem = tmp_path / "task01.pddl"
    domain.write_text(domain_text, encoding="utf-8")
    problem.write_text(problem_text, encoding="utf-8")
    assert main(["plan", str(domain), str(problem), "--time-limit", "2"]) == 0
    assert "join-flip" in capsys.readouterr().out
