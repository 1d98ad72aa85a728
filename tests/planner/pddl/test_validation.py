"""Tests of planner.pddl.validation: semantic errors of domains and problems, pinned."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from pddl_texts import domain_text, problem_text, where, write

from toolsmith.planner.errors import PDDLSemanticError
from toolsmith.planner.pddl.model import EQUALITY, Atom, Domain, Literal
from toolsmith.planner.pddl.parsing import parse_domain, parse_problem

# --- domain errors ----------------------------------------------------------------------------


def test_unknown_predicate_names_it_the_file_the_use_and_the_known(tmp_path: Path) -> None:
    text = domain_text("(clear ?x) (claer ?y)")
    path = write(tmp_path, "domain.pddl", text)
    expected = where(path, text, "(claer ?y)") + re.escape(
        "unknown predicate 'claer' (known: clear, free, on) in :action move"
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_domain(path)


def test_unknown_predicate_in_effect(tmp_path: Path) -> None:
    text = domain_text().replace("(not (clear ?y))", "(not (cleer ?y))")
    path = write(tmp_path, "domain.pddl", text)
    expected = where(path, text, "(cleer ?y)") + re.escape(
        "unknown predicate 'cleer' (known: clear, free, on) in :action move :effect"
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_domain(path)


def test_arity_mismatch(tmp_path: Path) -> None:
    text = domain_text("(clear ?x ?y)")
    path = write(tmp_path, "domain.pddl", text)
    expected = where(path, text, "(clear ?x ?y)") + re.escape(
        "(clear ?x ?y) in :action move: predicate clear takes 1 arguments, got 2"
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_domain(path)


def test_unknown_type_of_a_parameter(tmp_path: Path) -> None:
    text = domain_text().replace("?y - block)\n", "?y - blok)\n")
    path = write(tmp_path, "domain.pddl", text)
    with pytest.raises(PDDLSemanticError, match=where(path, text, "blok") + ".*'blok'"):
        parse_domain(path)


def test_unknown_type_of_a_predicate_argument(tmp_path: Path) -> None:
    text = domain_text().replace("?t - table", "?t - tabel")
    path = write(tmp_path, "domain.pddl", text)
    with pytest.raises(PDDLSemanticError, match=where(path, text, "tabel") + ".*'tabel'"):
        parse_domain(path)


def test_type_mismatch_of_an_argument(tmp_path: Path) -> None:
    text = domain_text("(clear ?x) (free ?y)")
    path = write(tmp_path, "domain.pddl", text)
    expected = where(path, text, "(free ?y)") + re.escape(
        "(free ?y) in :action move: ?y is a block, but free expects a table"
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_domain(path)


def test_argument_of_a_supertype_is_accepted(tmp_path: Path) -> None:
    # ?x is a block and clear takes a block; a parameter of the subtype small fits too.
    text = domain_text().replace("(?x - block ?y - block)", "(?x - small ?y - block)")
    domain = parse_domain(write(tmp_path, "domain.pddl", text))
    assert domain.actions[0].parameters[0] == ("?x", "small")


def test_variable_that_is_not_a_parameter(tmp_path: Path) -> None:
    text = domain_text("(clear ?x) (clear ?z)")
    path = write(tmp_path, "domain.pddl", text)
    expected = where(path, text, "?z") + re.escape(
        ":action move: variable ?z in (clear ?z) is not a parameter (parameters: ?x, ?y)"
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_domain(path)


def test_predicate_declared_twice(tmp_path: Path) -> None:
    text = domain_text().replace("(clear ?x - block)", "(clear ?x - block) (clear ?x ?y - block)")
    path = write(tmp_path, "domain.pddl", text)
    with pytest.raises(PDDLSemanticError, match="predicate 'clear' is declared twice"):
        parse_domain(path)


@pytest.mark.xfail(
    strict=True,
    raises=PDDLSemanticError,
    reason="the pddl library refuses an explicit '- object' on a predicate argument or "
    "parameter ('types ['object'] ... are not in available types'); object is PDDL's root type",
)
@pytest.mark.parametrize("where_typed", ["predicate", "parameter"])
def test_explicit_object_type_is_accepted(tmp_path: Path, where_typed: str) -> None:
    text = domain_text()
    if where_typed == "predicate":
        text = text.replace("(free ?t - table)", "(free ?t - object)")
    else:
        text = text.replace("?y - block)\n", "?y - object)\n")
    domain = parse_domain(write(tmp_path, "domain.pddl", text))
    assert "object" in {t for _, t in domain.actions[0].parameters} | set(domain.predicates["free"])


def test_either_type_is_refused(tmp_path: Path) -> None:
    text = domain_text().replace("(clear ?x - block)", "(clear ?x - (either block table))")
    path = write(tmp_path, "domain.pddl", text)
    with pytest.raises(
        PDDLSemanticError, match=r"clear: \(either \.\.\.\) types are not supported"
    ):
        parse_domain(path)


@pytest.mark.parametrize(
    "requirement",
    ["conditional-effects", "adl", "disjunctive-preconditions", "universal-preconditions"],
)
def test_unsupported_requirement_is_named(tmp_path: Path, requirement: str) -> None:
    text = domain_text(requirements=f" :{requirement}")
    path = write(tmp_path, "domain.pddl", text)
    expected = where(path, text, f":{requirement}") + re.escape(
        f"unsupported requirement :{requirement} (toolsmith supports"
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_domain(path)


def test_negative_precondition_needs_its_requirement(tmp_path: Path) -> None:
    text = domain_text("(clear ?x) (not (on ?x ?y))")
    path = write(tmp_path, "domain.pddl", text)
    expected = where(path, text, "not (on") + re.escape(
        ":action move: negative precondition (not (on ?x ?y)) needs the "
        ":negative-preconditions requirement"
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_domain(path)


def test_negative_precondition_with_its_requirement(tmp_path: Path) -> None:
    text = domain_text("(clear ?x) (not (on ?x ?y))", " :negative-preconditions")
    domain = parse_domain(write(tmp_path, "domain.pddl", text))
    assert Literal(Atom("on", ("?x", "?y")), positive=False) in domain.actions[0].precondition


def test_inequality_allowed_with_equality(tmp_path: Path) -> None:
    text = domain_text("(clear ?x) (not (= ?x ?y))", " :equality")
    domain = parse_domain(write(tmp_path, "domain.pddl", text))
    assert domain.actions[0].precondition == (
        Literal(Atom("clear", ("?x",))),
        Literal(Atom(EQUALITY, ("?x", "?y")), positive=False),
    )


def test_equality_needs_its_requirement(tmp_path: Path) -> None:
    text = domain_text("(clear ?x) (not (= ?x ?y))")
    path = write(tmp_path, "domain.pddl", text)
    with pytest.raises(PDDLSemanticError, match=re.escape(f"{path}:7: ") + ".*:equality"):
        parse_domain(path)


def test_equality_effect_is_refused(tmp_path: Path) -> None:
    text = domain_text(requirements=" :equality").replace("(not (clear ?y))", "(= ?x ?y)")
    path = write(tmp_path, "domain.pddl", text)
    with pytest.raises(PDDLSemanticError, match="an effect cannot be an equality"):
        parse_domain(path)


def test_disjunction_without_requirement_is_refused(tmp_path: Path) -> None:
    path = write(tmp_path, "domain.pddl", domain_text("(or (clear ?x) (clear ?y))"))
    with pytest.raises(PDDLSemanticError, match=re.escape(f"{path}:7: ") + ".*disjunctive"):
        parse_domain(path)


@pytest.mark.parametrize("formula", ["(not (and (clear ?x) (clear ?y)))", "(not (not (clear ?y)))"])
def test_negated_compound_formula_is_refused(tmp_path: Path, formula: str) -> None:
    text = domain_text(f"(clear ?x) {formula}", " :negative-preconditions")
    path = write(tmp_path, "domain.pddl", text)
    expected = (
        re.escape(f"{path}: :action move: unsupported formula (not (")
        + ".*"
        + re.escape("(toolsmith reads conjunctions of literals only)")
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_domain(path)


def test_unknown_action_lists_the_known(blocks: Domain) -> None:
    assert blocks.action("move").name == "move"
    with pytest.raises(PDDLSemanticError, match=r"unknown action 'jump' \(known: move\)"):
        blocks.action("jump")


# --- problem errors ---------------------------------------------------------------------------


def test_problem_for_another_domain(tmp_path: Path, blocks: Domain) -> None:
    text = problem_text(domain="kitchen")
    path = write(tmp_path, "p.pddl", text)
    expected = where(path, text, "kitchen") + re.escape(
        "problem is for domain 'kitchen' but the domain file defines 'blocks'"
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_problem(path, blocks)


def test_unknown_object_in_init(tmp_path: Path, blocks: Domain) -> None:
    text = problem_text(init="(clear a) (clear c)")
    path = write(tmp_path, "p.pddl", text)
    expected = where(path, text, "(clear c)") + re.escape(
        "unknown object 'c' (known: a, b, s, t) in :init"
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_problem(path, blocks)


def test_unknown_object_in_goal(tmp_path: Path, blocks: Domain) -> None:
    text = problem_text(goal="(on a c)")
    path = write(tmp_path, "p.pddl", text)
    expected = where(path, text, "(on a c)") + re.escape(
        "unknown object 'c' (known: a, b, s, t) in :goal"
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_problem(path, blocks)


def test_unknown_predicate_in_goal(tmp_path: Path, blocks: Domain) -> None:
    text = problem_text(goal="(onn a b)")
    path = write(tmp_path, "p.pddl", text)
    expected = where(path, text, "(onn a b)") + re.escape(
        "unknown predicate 'onn' (known: on, clear, free) in :goal"
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_problem(path, blocks)


def test_arity_mismatch_in_init(tmp_path: Path, blocks: Domain) -> None:
    text = problem_text(init="(on a)")
    path = write(tmp_path, "p.pddl", text)
    expected = where(path, text, "(on a)") + re.escape(
        "(on a) in :init: predicate on takes 2 arguments, got 1"
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_problem(path, blocks)


def test_type_mismatch_in_init(tmp_path: Path, blocks: Domain) -> None:
    text = problem_text(init="(clear a) (clear t)")
    path = write(tmp_path, "p.pddl", text)
    expected = where(path, text, "(clear t)") + re.escape(
        "(clear t) in :init: t is a table, but clear expects a block"
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_problem(path, blocks)


def test_object_of_a_subtype_is_accepted(tmp_path: Path, blocks: Domain) -> None:
    problem = parse_problem(write(tmp_path, "p.pddl", problem_text(init="(clear s)")), blocks)
    assert problem.init == {Atom("clear", ("s",))}


def test_unknown_type_of_an_object(tmp_path: Path, blocks: Domain) -> None:
    text = problem_text().replace("t - table", "t - tabel")
    path = write(tmp_path, "p.pddl", text)
    expected = where(path, text, "tabel") + re.escape("unknown type 'tabel' (known: table")
    with pytest.raises(PDDLSemanticError, match=expected + r".*\) for t in :objects"):
        parse_problem(path, blocks)


@pytest.mark.parametrize("goal", ["(:goal (and))", "(:goal (and ))"])
def test_empty_goal(tmp_path: Path, blocks: Domain, goal: str) -> None:
    text = problem_text().replace("(:goal (and (on a b)))", goal)
    path = write(tmp_path, "p.pddl", text)
    expected = where(path, text, ":goal") + re.escape(
        "the goal is empty (expected (:goal (and ...)))"
    )
    with pytest.raises(PDDLSemanticError, match=expected):
        parse_problem(path, blocks)


def test_negative_goal_is_read(tmp_path: Path) -> None:
    text = domain_text(requirements=" :negative-preconditions")
    domain = parse_domain(write(tmp_path, "domain.pddl", text))
    problem = parse_problem(write(tmp_path, "p.pddl", problem_text(goal="(not (clear a))")), domain)
    assert problem.goal == (Literal(Atom("clear", ("a",)), positive=False),)


def test_disjunctive_goal_is_refused(tmp_path: Path, blocks: Domain) -> None:
    path = write(tmp_path, "p.pddl", problem_text(goal="(or (on a b) (on b a))"))
    with pytest.raises(PDDLSemanticError, match=re.escape(f"{path}:4: ") + ".*disjunctive"):
        parse_problem(path, blocks)


def test_negative_goal_needs_the_requirement(tmp_path: Path) -> None:
    domain = tmp_path / "d.pddl"
    domain.write_text(
        "(define (domain d) (:requirements :strips) (:predicates (p) (q))"
        " (:action a :parameters () :precondition (p) :effect (not (p))))"
    )
    problem = tmp_path / "p.pddl"
    problem.write_text("(define (problem x) (:domain d) (:init (p)) (:goal (and (not (p)))))")
    parsed = parse_domain(domain)
    with pytest.raises(PDDLSemanticError, match=r"p.pddl:1:\d+: :goal: negative goal"):
        parse_problem(problem, parsed)
