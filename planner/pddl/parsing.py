"""Read PDDL files with the ``pddl`` library into the immutable values of :mod:`.model`.

The ``pddl`` library's grammar is compiled once and cached on disk by Lark, so a fresh process
parses a domain in tens of milliseconds. Everything the library does not check (unknown
predicates, arities, types of arguments, undeclared objects, unsupported requirements, an empty
goal) is checked here, and every error names the file and, where it can be found, the line.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from toolsmith.planner.errors import PDDLSemanticError, PDDLSyntaxError, PlannerError
from toolsmith.planner.files import read_text
from toolsmith.planner.pddl.locate import locate
from toolsmith.planner.pddl.model import OBJECT, Atom, Domain, Literal, Problem
from toolsmith.planner.pddl.validation import (
    atom_from_library,
    convert_action,
    convert_goal,
    natural_key,
    validate_domain,
    validate_problem,
)
from toolsmith.planner.time_limit import TimeLimit

if TYPE_CHECKING:
    from lark import Lark

SUPPORTED_REQUIREMENTS = frozenset({"strips", "typing", "negative-preconditions", "equality"})


@cache
def _lark() -> Lark:
    """Return the ``pddl`` library's LALR parser for domains and problems, cached on disk."""
    from lark import Lark
    from pddl.parser import GRAMMAR_FILE, PARSERS_DIRECTORY  # type: ignore[import-untyped]

    return Lark(
        GRAMMAR_FILE.read_text(encoding="utf-8"),
        parser="lalr",
        import_paths=[PARSERS_DIRECTORY],
        start=["domain", "problem"],
        propagate_positions=True,
        cache=True,
    )


def _read(path: Path) -> str:
    """Return the text of a PDDL file (UTF-8), or raise a one-line error naming it."""
    if path.is_dir():
        raise PDDLSyntaxError(f"{path}: is a directory, expected a PDDL file")
    if not path.exists():
        raise PDDLSyntaxError(f"{path}: no such file")
    try:
        return read_text(path)
    except PlannerError as exc:
        raise PDDLSyntaxError(str(exc)) from None


def _where(source: str, text: str, token: str | None) -> str:
    """Return ``file:line:col`` for ``token`` in ``text``, or just ``file``."""
    position = locate(text, token) if token else ""
    return f"{source}:{position}" if position else source


def _transform(text: str, start: str, source: str) -> Any:
    """Parse ``text`` with the library and return its Domain or Problem object.

    Raises:
        PDDLSyntaxError: The text does not parse, with the line and column Lark reports.

    """
    from lark.exceptions import UnexpectedInput, VisitError
    from pddl.parser.domain import DomainTransformer  # type: ignore[import-untyped]
    from pddl.parser.problem import ProblemTransformer  # type: ignore[import-untyped]

    try:
        tree = _lark().parse(text, start=start)
    except UnexpectedInput as exc:
        found = getattr(exc, "token", None) or getattr(exc, "char", None)
        what = f"unexpected {found!r}" if found else "unexpected end of file"
        if str(found) == "":
            what = "unexpected end of file (unbalanced parentheses?)"
        raise PDDLSyntaxError(f"{source}:{exc.line}:{exc.column}: syntax error: {what}") from None
    transformer = DomainTransformer() if start == "domain" else ProblemTransformer()
    try:
        return transformer.transform(tree)
    except VisitError as exc:
        message = _library_message(exc.orig_exc)
        quoted = re.search(r"'([^'\s]+)'", message)
        meta = getattr(exc.obj, "meta", None)
        line = getattr(meta, "line", None)
        where = _where(source, text, quoted.group(1)) if quoted else source
        if where == source and line:
            where = f"{source}:{line}"
        raise PDDLSemanticError(f"{where}: {message}") from None
    # The library raises assorted built-in exceptions on malformed input; they are all bad
    # input, reported as one line.
    except Exception as exc:
        raise PDDLSemanticError(f"{source}: {_library_message(exc)}") from None


_UNKNOWN_TYPE = re.compile(r"types \['([^']+)'\] of (.+?) are not in available types \{(.*)\}")


def _library_message(exc: BaseException) -> str:
    """Return a one-line message for an exception raised inside the ``pddl`` library."""
    message = " ".join(str(exc).split()) or type(exc).__name__
    unknown = _UNKNOWN_TYPE.search(message)
    if unknown:
        # The library lists the known types as a set, in hash order: sort them.
        known = sorted(t.strip(" '") for t in unknown.group(3).split(",") if t.strip())
        what = unknown.group(2).replace("Variable(", "?").replace("Constant(", "").rstrip(")")
        return f"unknown type '{unknown.group(1)}' for {what} (known: {', '.join(known)})"
    return message[:300]


def parse_domain(path: str | Path, limit: TimeLimit | None = None) -> Domain:
    """Parse and validate a PDDL domain file.

    Args:
        path: The domain file.
        limit: A time limit, checked right after the parse (which cannot be interrupted).

    Returns:
        The validated domain.

    Raises:
        PDDLSyntaxError: The file is missing or does not parse.
        PDDLSemanticError: The domain is inconsistent or needs an unsupported requirement.
        TimeLimitReached: ``limit`` passed while parsing.

    """
    source = str(path)
    text = _read(Path(path))
    lib = _transform(text, "domain", source)
    if limit is not None:
        limit.check("parsing")
    requirements = frozenset(str(r).lstrip(":") for r in lib.requirements)
    unsupported = sorted(requirements - SUPPORTED_REQUIREMENTS)
    if unsupported:
        names = ", ".join(":" + r for r in unsupported)
        raise PDDLSemanticError(
            f"{_where(source, text, ':' + unsupported[0])}: unsupported requirement {names} "
            f"(toolsmith supports :strips, :typing, :negative-preconditions, :equality)"
        )
    types = {
        str(name): str(parent or OBJECT) for name, parent in lib.types.items() if name != OBJECT
    }
    constants = {
        str(c.name): _single_type(c.type_tags, source, text, str(c.name))
        for c in sorted(lib.constants, key=lambda c: natural_key(c.name))
    }
    predicates: dict[str, tuple[str, ...]] = {}
    for pred in lib.predicates:
        if str(pred.name) in predicates:
            # The library keeps both declarations in a set; which one won was up to hashing.
            raise PDDLSemanticError(
                f"{_where(source, text, str(pred.name))}: predicate {pred.name!r} "
                "is declared twice with different arguments"
            )
        predicates[str(pred.name)] = tuple(
            _single_type(t.type_tags, source, text, pred.name) for t in pred.terms
        )
    order = {name: text.find(name) for name in (a.name for a in lib.actions)}
    actions = tuple(
        convert_action(a, source, text)
        for a in sorted(lib.actions, key=lambda a: (order[a.name], a.name))
    )
    domain = Domain(str(lib.name), requirements, types, constants, predicates, actions, source)
    validate_domain(domain, text)
    return domain


def _single_type(tags: frozenset[str], source: str, text: str, name: str) -> str:
    """Return the one type of a typed name (``object`` when untyped); ``either`` is refused."""
    if not tags:
        return OBJECT
    if len(tags) > 1:
        where = _where(source, text, name)
        raise PDDLSemanticError(f"{where}: {name}: (either ...) types are not supported")
    return str(next(iter(tags)))


def parse_problem(path: str | Path, domain: Domain, limit: TimeLimit | None = None) -> Problem:
    """Parse a PDDL problem file and validate it against its domain.

    Args:
        path: The problem file.
        domain: The parsed domain it must belong to.
        limit: A time limit, checked right after the parse (which cannot be interrupted) and
            after the validation.

    Returns:
        The validated problem.

    Raises:
        PDDLSyntaxError: The file is missing or does not parse.
        PDDLSemanticError: The problem is inconsistent with the domain or has an empty goal.
        TimeLimitReached: ``limit`` passed while parsing.

    """
    source = str(path)
    text = _read(Path(path))
    lib = _transform(text, "problem", source)
    if limit is not None:
        limit.check("parsing")
    if str(lib.domain_name) != domain.name:
        raise PDDLSemanticError(
            f"{_where(source, text, lib.domain_name)}: problem is for domain "
            f"{lib.domain_name!r} but the domain file defines {domain.name!r}"
        )
    objects = {
        str(o.name): _single_type(o.type_tags, source, text, str(o.name))
        for o in sorted(lib.objects, key=lambda o: natural_key(o.name))
    }
    init: set[Atom] = set()
    for fact in lib.init:
        atom = atom_from_library(fact, source, text)
        if atom is None:
            raise PDDLSemanticError(f"{source}: init: expected ground atoms, got {fact}")
        init.add(atom)
    goal: tuple[Literal, ...] = convert_goal(lib.goal, source, text)
    if not goal:
        where = _where(source, text, ":goal")
        raise PDDLSemanticError(f"{where}: the goal is empty (expected (:goal (and ...)))")
    problem = Problem(str(lib.name), domain.name, objects, frozenset(init), goal, source)
    validate_problem(domain, problem, text)
    if limit is not None:
        limit.check("parsing")
    return problem
