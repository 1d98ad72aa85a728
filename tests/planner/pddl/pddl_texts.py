"""PDDL texts and helpers shared by the tests of planner.pddl: a small blocks domain."""

from __future__ import annotations

import re
from pathlib import Path

DOMAIN = """\
(define (domain blocks)
  (:requirements :strips :typing{requirements})
  (:types block - object small - block table)
  (:predicates (on ?x - block ?y - block) (clear ?x - block) (free ?t - table))
  (:action move
    :parameters (?x - block ?y - block)
    :precondition (and {precondition})
    :effect (and (on ?x ?y) (not (clear ?y)))))
"""

PROBLEM = """\
(define (problem p1) (:domain {domain})
  (:objects a b - block s - small t - table)
  (:init {init})
  (:goal (and {goal})))
"""


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def domain_text(precondition: str = "(clear ?x) (clear ?y)", requirements: str = "") -> str:
    return DOMAIN.format(precondition=precondition, requirements=requirements)


def problem_text(
    init: str = "(clear a) (clear b)", goal: str = "(on a b)", domain: str = "blocks"
) -> str:
    return PROBLEM.format(init=init, goal=goal, domain=domain)


def position(text: str, snippet: str) -> str:
    """Return the 1-based ``line:col`` of the first occurrence of ``snippet`` in ``text``."""
    offset = text.index(snippet)
    line = text.count("\n", 0, offset) + 1
    column = offset - (text.rfind("\n", 0, offset) + 1) + 1
    return f"{line}:{column}"


def where(path: Path, text: str, snippet: str) -> str:
    """Return the escaped ``file:line:col`` prefix of an error about ``snippet``."""
    return re.escape(f"{path}:{position(text, snippet)}: ")
