"""Tests of planner.pddl.parsing: real and embedded tasks parse; syntax and file errors."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from pddl_texts import domain_text, problem_text, write

from toolsmith.planner.data import DEFAULT_DOMAIN, DEFAULT_PROBLEM
from toolsmith.planner.errors import PDDLSemanticError, PDDLSyntaxError, PlannerError
from toolsmith.planner.feature_score import TOOLS
from toolsmith.planner.pddl.model import Atom, Domain, Literal
from toolsmith.planner.pddl.parsing import SUPPORTED_REQUIREMENTS, parse_domain, parse_problem

# --- the real tasks -------------------------------------------------------------------------


@pytest.mark.parametrize("tool", TOOLS)
def test_real_task_parses(tool: str, real_task_files: dict[str, tuple[Path, Path]]) -> None:
    domain_file, problem_file = real_task_files[tool]
    domain = parse_domain(domain_file)
    problem = parse_problem(problem_file, domain)
    assert problem.domain_name == domain.name
    join = domain.action(f"join-{tool}")
    assert [t for _, t in join.parameters] == ["cons-part", "cons-part"]
    parts = [o for o, t in problem.objects.items() if t == "cons-part"]
    assert parts == [f"obj{i}" for i in range(10)]
    assert problem.goal
    assert all(lit.positive for lit in problem.goal)
    assert domain.source == str(domain_file)
    assert problem.source == str(problem_file)


def test_embedded_default_task_parses() -> None:
    domain = parse_domain(DEFAULT_DOMAIN)
    problem = parse_problem(DEFAULT_PROBLEM, domain)
    assert domain.name == "kitchen"
    assert Literal(Atom("cooked", ("eggs",))) in problem.goal
    parts = [o for o, t in problem.objects.items() if t == "part"]
    assert parts == [f"obj{i}" for i in range(10)]


def test_valid_domain_and_problem(tmp_path: Path) -> None:
    domain = parse_domain(write(tmp_path, "domain.pddl", domain_text()))
    assert domain.name == "blocks"
    assert domain.requirements == {"strips", "typing"}
    assert domain.types == {"block": "object", "small": "block", "table": "object"}
    assert domain.predicates == {
        "on": ("block", "block"),
        "clear": ("block",),
        "free": ("table",),
    }
    (move,) = domain.actions
    assert move.parameters == (("?x", "block"), ("?y", "block"))
    assert move.precondition == (
        Literal(Atom("clear", ("?x",))),
        Literal(Atom("clear", ("?y",))),
    )
    assert move.add_effects == (Atom("on", ("?x", "?y")),)
    assert move.del_effects == (Atom("clear", ("?y",)),)
    problem = parse_problem(write(tmp_path, "p.pddl", problem_text()), domain)
    assert problem.objects == {"a": "block", "b": "block", "s": "small", "t": "table"}
    assert problem.init == {Atom("clear", ("a",)), Atom("clear", ("b",))}
    assert problem.goal == (Literal(Atom("on", ("a", "b"))),)


def test_objects_sorted_naturally(tmp_path: Path) -> None:
    text = domain_text().replace("(:predicates", "(:constants c10 c2 c1 - block)\n  (:predicates")
    domain = parse_domain(write(tmp_path, "domain.pddl", text))
    assert list(domain.constants) == ["c1", "c2", "c10"]


def test_supported_requirements() -> None:
    assert {"strips", "typing", "negative-preconditions", "equality"} == SUPPORTED_REQUIREMENTS


# --- syntax errors and unreadable files -----------------------------------------------------


def test_syntax_error_names_file_line_and_column(tmp_path: Path) -> None:
    text = "(define (domain d)\n  (:requirements :strips)\n  (:predicates (p)) ) )\n"
    path = write(tmp_path, "bad.pddl", text)
    with pytest.raises(PDDLSyntaxError, match=re.escape(f"{path}:3:") + r"\d+: syntax error"):
        parse_domain(path)


def test_syntax_error_on_misplaced_keyword(tmp_path: Path) -> None:
    text = (
        "(define (domain d)\n (:requirements :strips)\n (:predicates (p))\n"
        " (:action a :parameters () :precondition (and (p) :effect (p)))"
    )
    path = write(tmp_path, "bad.pddl", text)
    expected = re.escape(f"{path}:4:{text.splitlines()[3].index(':effect') + 1}: syntax error")
    with pytest.raises(PDDLSyntaxError, match=expected + ".*:effect"):
        parse_domain(path)


def test_unbalanced_parentheses_say_end_of_file(tmp_path: Path) -> None:
    path = write(
        tmp_path, "bad.pddl", "(define (domain d)\n (:requirements :strips)\n (:predicates (p)\n"
    )
    with pytest.raises(PDDLSyntaxError, match=re.escape(f"{path}:") + r"\d+:\d+: .*end of file"):
        parse_domain(path)


def test_empty_file_is_a_syntax_error(tmp_path: Path) -> None:
    path = write(tmp_path, "empty.pddl", "")
    with pytest.raises(PDDLSyntaxError, match=re.escape(f"{path}:1:1: syntax error")):
        parse_domain(path)


def test_syntax_error_in_problem(tmp_path: Path, blocks: Domain) -> None:
    path = write(tmp_path, "p.pddl", problem_text().replace("(:init", "(:init ("))
    with pytest.raises(PDDLSyntaxError, match=re.escape(f"{path}:3:") + r"\d+: syntax error"):
        parse_problem(path, blocks)


def test_missing_file(tmp_path: Path, blocks: Domain) -> None:
    path = tmp_path / "nope.pddl"
    with pytest.raises(PDDLSyntaxError, match=re.escape(f"{path}: no such file")):
        parse_domain(path)
    with pytest.raises(PDDLSyntaxError, match=re.escape(f"{path}: no such file")):
        parse_problem(path, blocks)


def test_directory_instead_of_file(tmp_path: Path) -> None:
    with pytest.raises(PDDLSyntaxError, match=re.escape(f"{tmp_path}: is a directory")):
        parse_domain(tmp_path)


def test_undecodable_file(tmp_path: Path) -> None:
    path = tmp_path / "binary.pddl"
    path.write_bytes(b"\xff\xfe(define")
    expected = f"{path}: not UTF-8 text: byte 0xff at byte offset 0"
    with pytest.raises(PDDLSyntaxError, match=re.escape(expected)):
        parse_domain(path)


def test_a_bad_byte_inside_a_problem_names_its_offset(tmp_path: Path) -> None:
    path = tmp_path / "task.pddl"
    path.write_bytes(b"(define (problem p)\n; caf\xe9\n)")
    expected = r"task\.pddl: not UTF-8 text: byte 0xe9 at byte offset 25"
    with pytest.raises(PDDLSyntaxError, match=expected):
        parse_domain(path)


def test_a_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    path = tmp_path / "domain.pddl"
    path.write_bytes(b"\xef\xbb\xbf" + domain_text().encode("utf-8"))
    assert parse_domain(path).name == "blocks"


def test_errors_are_planner_errors() -> None:
    assert issubclass(PDDLSyntaxError, PlannerError)
    assert issubclass(PDDLSemanticError, PlannerError)
