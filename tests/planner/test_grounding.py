"""Tests of planner.grounding on tiny hand-written domains and the real cooking flip task."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from toolsmith.planner.errors import GroundingError
from toolsmith.planner.grounding import ground
from toolsmith.planner.pddl.model import Atom, Literal, Problem
from toolsmith.planner.pddl.parsing import parse_domain, parse_problem
from toolsmith.planner.task import Operator, Task

REQUIREMENTS = "(:requirements :strips :typing :negative-preconditions :equality)"


def ground_text(tmp_path: Path, domain: str, problem: str, relevance: bool = True) -> Task:
    domain_file = tmp_path / "domain.pddl"
    problem_file = tmp_path / "problem.pddl"
    domain_file.write_text(domain, encoding="utf-8")
    problem_file.write_text(problem, encoding="utf-8")
    parsed = parse_domain(domain_file)
    return ground(parsed, parse_problem(problem_file, parsed), relevance=relevance)


def ops(task: Task, name: str) -> list[Operator]:
    return [op for op in task.operators if op.name == name]


def args_of(task: Task, name: str) -> set[tuple[str, ...]]:
    return {op.args for op in ops(task, name)}


def texts(task: Task, indices: tuple[int, ...] | frozenset[int]) -> set[str]:
    return {task.facts[i] for i in indices}


ROADS = f"""
(define (domain roads)
  {REQUIREMENTS}
  (:types place vehicle)
  (:predicates (at ?v - vehicle ?p - place) (road ?a - place ?b - place))
  (:action drive
    :parameters (?v - vehicle ?a - place ?b - place)
    :precondition (and (at ?v ?a) (road ?a ?b))
    :effect (and (at ?v ?b) (not (at ?v ?a)))))
"""

ROADS_PROBLEM = """
(define (problem trip) (:domain roads)
  (:objects p q r s - place car - vehicle)
  (:init (at car p) (road p q) (road q r) (road r p) (road s p))
  (:goal (and (at car r))))
"""


def test_static_predicate_is_eliminated(tmp_path: Path) -> None:
    task = ground_text(tmp_path, ROADS, ROADS_PROBLEM)
    assert not any(fact.startswith("(road") for fact in task.facts)
    # Only roads of the initial state give operators; s is never reached (no road into it).
    assert args_of(task, "drive") == {("car", "p", "q"), ("car", "q", "r"), ("car", "r", "p")}
    drive_pq = next(op for op in ops(task, "drive") if op.args == ("car", "p", "q"))
    assert texts(task, drive_pq.pre) == {"(at car p)"}
    assert texts(task, drive_pq.add) == {"(at car q)"}
    assert texts(task, drive_pq.delete) == {"(at car p)"}
    assert texts(task, task.init) == {"(at car p)"}
    assert texts(task, task.goals) == {"(at car r)"}


def test_operator_unreachable_in_the_relaxation_is_pruned(tmp_path: Path) -> None:
    # drive s -> p has its static road but needs (at car s), which nothing adds.
    task = ground_text(tmp_path, ROADS, ROADS_PROBLEM, relevance=False)
    assert ("car", "s", "p") not in args_of(task, "drive")
    assert "(at car s)" not in task.facts


TYPED = f"""
(define (domain typed)
  {REQUIREMENTS}
  (:types tool - object hammer - tool mallet - hammer place)
  (:predicates (at ?p - place ?x) (held ?x - tool))
  (:action take
    :parameters (?x - hammer ?p - place)
    :precondition (at ?p ?x)
    :effect (and (held ?x) (not (at ?p ?x)))))
"""

TYPED_PROBLEM = """
(define (problem typed1) (:domain typed)
  (:objects h - hammer m - mallet w - tool rock - object shelf - place)
  (:init (at shelf h) (at shelf m) (at shelf w) (at shelf rock))
  (:goal (and (held h) (held m))))
"""


def test_typed_parameters_bind_only_objects_of_the_type_or_a_subtype(tmp_path: Path) -> None:
    task = ground_text(tmp_path, TYPED, TYPED_PROBLEM, relevance=False)
    assert args_of(task, "take") == {("h", "shelf"), ("m", "shelf")}


EQUALITY = f"""
(define (domain pairs)
  {REQUIREMENTS}
  (:types item)
  (:predicates (free ?x - item) (linked ?x - item ?y - item) (self ?x - item))
  (:action link
    :parameters (?x - item ?y - item)
    :precondition (and (free ?x) (not (= ?x ?y)))
    :effect (linked ?x ?y))
  (:action loop
    :parameters (?x - item ?y - item)
    :precondition (and (free ?x) (= ?x ?y))
    :effect (self ?x)))
"""

EQUALITY_PROBLEM = """
(define (problem pairs1) (:domain pairs)
  (:objects a b c - item)
  (:init (free a) (free b) (free c))
  (:goal (and (linked a b) (self c))))
"""


def test_equality_and_inequality_preconditions(tmp_path: Path) -> None:
    task = ground_text(tmp_path, EQUALITY, EQUALITY_PROBLEM, relevance=False)
    items = ("a", "b", "c")
    assert args_of(task, "link") == {(x, y) for x in items for y in items if x != y}
    assert args_of(task, "loop") == {(x, x) for x in items}
    # (free ?x) is static here, so no fact is left of it and the operators need nothing.
    assert all(op.pre == () and op.neg == () for op in task.operators)
    assert not any(fact.startswith(("(=", "(free")) for fact in task.facts)


SWITCH = f"""
(define (domain switch)
  {REQUIREMENTS}
  (:types lamp)
  (:predicates (on ?l - lamp) (broken ?l - lamp) (seen ?l - lamp) (spare ?l - lamp))
  (:action switch-on
    :parameters (?l - lamp)
    :precondition (and (not (on ?l)) (not (broken ?l)))
    :effect (on ?l))
  (:action smash
    :parameters (?l - lamp)
    :precondition (on ?l)
    :effect (and (broken ?l) (not (on ?l))))
  (:action look
    :parameters (?l - lamp)
    :precondition (and (on ?l) (not (spare ?l)))
    :effect (seen ?l)))
"""

SWITCH_PROBLEM = """
(define (problem switch1) (:domain switch)
  (:objects l1 l2 - lamp)
  (:init (spare l2))
  (:goal (and (seen l1) (broken l1))))
"""


def test_negative_preconditions_become_operator_neg(tmp_path: Path) -> None:
    task = ground_text(tmp_path, SWITCH, SWITCH_PROBLEM, relevance=False)
    (on_l1,) = (op for op in ops(task, "switch-on") if op.args == ("l1",))
    assert on_l1.pre == ()
    assert texts(task, on_l1.neg) == {"(on l1)", "(broken l1)"}
    assert on_l1.applicable(task.initial_state)
    assert not on_l1.applicable(1 << task.fact_index["(on l1)"])
    assert not on_l1.applicable(1 << task.fact_index["(broken l1)"])


def test_static_negative_precondition_is_evaluated_when_grounding(tmp_path: Path) -> None:
    # spare is static: look(l2) is impossible and look(l1) keeps only the fluent precondition.
    task = ground_text(tmp_path, SWITCH, SWITCH_PROBLEM, relevance=False)
    (look,) = ops(task, "look")
    assert look.args == ("l1",)
    assert look.neg == ()
    assert texts(task, look.pre) == {"(on l1)"}
    assert not any(fact.startswith("(spare") for fact in task.facts)


def test_relevance_drops_operators_no_goal_depends_on(tmp_path: Path) -> None:
    full = ground_text(tmp_path, SWITCH, SWITCH_PROBLEM, relevance=False)
    pruned = ground_text(tmp_path, SWITCH, SWITCH_PROBLEM, relevance=True)
    # Nothing about l2 matters for a goal on l1.
    assert {op.label for op in full.operators} == {
        "(switch-on l1)",
        "(switch-on l2)",
        "(smash l1)",
        "(smash l2)",
        "(look l1)",
    }
    assert {op.label for op in pruned.operators} == {"(switch-on l1)", "(smash l1)", "(look l1)"}
    assert not any("l2" in fact for fact in pruned.facts)


KITCHEN = f"""
(define (domain kitchen)
  {REQUIREMENTS}
  (:types food)
  (:predicates (raw ?x - food) (ready ?x - food) (done ?x - food) (noise))
  (:action prepare
    :parameters (?x - food)
    :precondition (raw ?x)
    :effect (ready ?x))
  (:action cook
    :parameters (?x - food)
    :precondition (ready ?x)
    :effect (done ?x))
  (:action sing
    :parameters ()
    :precondition (and)
    :effect (noise)))
"""

KITCHEN_PROBLEM = """
(define (problem kitchen1) (:domain kitchen)
  (:objects a b - food)
  (:init (ready a) (raw b))
  (:goal (and (done a) (done b))))
"""


def test_facts_never_changed_are_removed_from_preconditions(tmp_path: Path) -> None:
    task = ground_text(tmp_path, KITCHEN, KITCHEN_PROBLEM)
    # (ready a) holds initially and no operator changes it (raw is static, so no prepare(a)).
    assert "(ready a)" not in task.facts
    (cook_a,) = (op for op in ops(task, "cook") if op.args == ("a",))
    assert cook_a.pre == ()
    (cook_b,) = (op for op in ops(task, "cook") if op.args == ("b",))
    assert texts(task, cook_b.pre) == {"(ready b)"}
    assert args_of(task, "prepare") == {("b",)}
    assert texts(task, task.goals) == {"(done a)", "(done b)"}


def test_relevance_drops_an_operator_whose_effects_nothing_needs(tmp_path: Path) -> None:
    full = ground_text(tmp_path, KITCHEN, KITCHEN_PROBLEM, relevance=False)
    pruned = ground_text(tmp_path, KITCHEN, KITCHEN_PROBLEM)
    assert ops(full, "sing") and "(noise)" in full.facts
    assert not ops(pruned, "sing")
    assert "(noise)" not in pruned.facts


def test_relevance_keeps_plans_possible(tmp_path: Path) -> None:
    task = ground_text(tmp_path, KITCHEN, KITCHEN_PROBLEM)
    state = task.initial_state
    for label in ("(prepare b)", "(cook a)", "(cook b)"):
        (op,) = (o for o in task.operators if o.label == label)
        assert op.applicable(state)
        state = op.apply(state)
    assert task.is_goal(state)


def test_problem_of_another_domain_is_refused(tmp_path: Path) -> None:
    domain_file = tmp_path / "domain.pddl"
    domain_file.write_text(KITCHEN, encoding="utf-8")
    goal = (Literal(Atom("noise", ())),)
    problem = Problem("p", "elsewhere", {}, frozenset(), goal, "p.pddl")
    expected = re.escape("p.pddl: problem is for domain 'elsewhere'")
    with pytest.raises(GroundingError, match=expected):
        ground(parse_domain(domain_file), problem)


def test_grounding_is_deterministic(tmp_path: Path) -> None:
    first = ground_text(tmp_path, SWITCH, SWITCH_PROBLEM)
    second = ground_text(tmp_path, SWITCH, SWITCH_PROBLEM)
    assert first == second


def test_real_flip_task_has_ninety_identical_join_flip_operators(
    real_task_files: dict[str, tuple[Path, Path]],
) -> None:
    domain_file, problem_file = real_task_files["flip"]
    domain = parse_domain(domain_file)
    task = ground(domain, parse_problem(problem_file, domain))
    joins = ops(task, "join-flip")
    assert len(joins) == 90
    parts = [f"obj{i}" for i in range(10)]
    assert {op.args for op in joins} == {(x, y) for x in parts for y in parts if x != y}
    assert len({(op.pre, op.neg, op.add, op.delete) for op in joins}) == 1
    assert texts(task, joins[0].add) == {"(haveSpatula)"}
    assert joins[0].pre == ()
    assert not any(fact.startswith("(isDiff") for fact in task.facts)
