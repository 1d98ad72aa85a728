"""Convert the ``pddl`` library's formulas to toolsmith atoms and check them against the domain.

Only conjunctions of (possibly negated) atoms and equalities are accepted; anything else
(disjunction, quantifiers, conditional effects, numeric fluents) is refused with a message.
"""

from __future__ import annotations

import difflib
import re
from typing import Any

from toolsmith.planner.errors import PDDLSemanticError
from toolsmith.planner.pddl.locate import locate
from toolsmith.planner.pddl.model import EQUALITY, ActionSchema, Atom, Domain, Literal, Problem

_DIGITS = re.compile(r"(\d+)")


def natural_key(name: str) -> tuple[Any, ...]:
    """Sort key that orders ``obj2`` before ``obj10``."""
    return tuple(int(part) if part.isdigit() else part for part in _DIGITS.split(name))


def _term_name(term: Any) -> str:
    """Return ``?x`` for a library variable and the name for a constant."""
    name = str(term.name)
    return name if type(term).__name__ == "Constant" else "?" + name


def atom_from_library(formula: Any, source: str, text: str) -> Atom | None:
    """Return the atom of a library ``Predicate`` or ``EqualTo``; ``None`` for anything else."""
    kind = type(formula).__name__
    if kind == "Predicate":
        return Atom(str(formula.name), tuple(_term_name(t) for t in formula.terms))
    if kind == "EqualTo":
        return Atom(EQUALITY, (_term_name(formula.left), _term_name(formula.right)))
    return None


def literals_of(formula: Any, source: str, text: str, context: str) -> tuple[Literal, ...]:
    """Flatten a conjunction of literals; refuse other connectives.

    Args:
        formula: A library formula, or ``None`` for an empty precondition.
        source: File name for messages.
        text: File text, to find the line of a bad construct.
        context: Where the formula is, e.g. ``:action flip``.

    Raises:
        PDDLSemanticError: The formula is not a conjunction of literals.

    """
    if formula is None:
        return ()
    kind = type(formula).__name__
    if kind == "And":
        return tuple(
            lit for part in formula.operands for lit in literals_of(part, source, text, context)
        )
    if kind == "Not":
        inner = atom_from_library(formula.argument, source, text)
        if inner is not None:
            return (Literal(inner, positive=False),)
    atom = atom_from_library(formula, source, text)
    if atom is not None:
        return (Literal(atom),)
    raise PDDLSemanticError(
        f"{source}: {context}: unsupported formula {' '.join(str(formula).split())[:80]} "
        "(toolsmith reads conjunctions of literals only)"
    )


def convert_action(action: Any, source: str, text: str) -> ActionSchema:
    """Convert a library action into an :class:`ActionSchema`."""
    context = f":action {action.name}"
    params = []
    for var in action.parameters:
        tags = sorted(var.type_tags)
        params.append(("?" + str(var.name), str(tags[0]) if tags else "object"))
    precondition = literals_of(action.precondition, source, text, context)
    effects = literals_of(action.effect, source, text, context + " :effect")
    for lit in effects:
        if lit.atom.predicate == EQUALITY:
            raise PDDLSemanticError(f"{source}: {context}: an effect cannot be an equality")
    names = [var for var, _ in params]
    for lit in (*precondition, *effects):
        for term in lit.atom.terms:
            if term.startswith("?") and term not in names:
                raise PDDLSemanticError(
                    f"{_where(source, text, term, context)}: {context}: variable {term} in "
                    f"{lit.atom} is not a parameter (parameters: {', '.join(names) or 'none'})"
                )
    return ActionSchema(
        name=str(action.name),
        parameters=tuple(params),
        precondition=precondition,
        add_effects=tuple(lit.atom for lit in effects if lit.positive),
        del_effects=tuple(lit.atom for lit in effects if not lit.positive),
    )


def convert_goal(formula: Any, source: str, text: str) -> tuple[Literal, ...]:
    """Convert a library goal into ground literals."""
    return literals_of(formula, source, text, ":goal")


def _unknown(kind: str, name: str, known: list[str]) -> str:
    """Return ``unknown <kind> 'name' (known: a, b, ...)`` with the closest names first."""
    close = difflib.get_close_matches(name, known, n=3)
    rest = [k for k in sorted(known) if k not in close]
    listed = ", ".join((close + rest)[:8]) + (", ..." if len(known) > 8 else "")
    return f"unknown {kind} {name!r} (known: {listed})"


def _anchor(context: str) -> str:
    """Return a regular expression for the start of a context such as ``:action flip``."""
    parts = context.split()
    if parts[0] == ":action" and len(parts) > 1:
        return r"\(:action\s+" + re.escape(parts[1]) + r"(?![\w\-])"
    return r"\(" + re.escape(parts[0])


def _where(source: str, text: str, token: str, context: str | None = None) -> str:
    """Return ``file:line:col`` of ``token`` (see :func:`~toolsmith.planner.pddl.locate.locate`)."""
    position = locate(text, token, _anchor(context) if context else None)
    return f"{source}:{position}" if position else source


def _check_atom(
    domain: Domain,
    atom: Atom,
    term_types: dict[str, str],
    where: tuple[str, str, str],
) -> None:
    """Check one atom: predicate known, arity right, each term declared and of a fitting type."""
    source, text, context = where
    if atom.predicate == EQUALITY:
        if "equality" not in domain.requirements:
            raise PDDLSemanticError(
                f"{_where(source, text, '=', context)}: {context}: "
                "'=' needs the :equality requirement"
            )
        expected: tuple[str, ...] = ("object", "object")
    elif atom.predicate not in domain.predicates:
        message = _unknown("predicate", atom.predicate, list(domain.predicates))
        raise PDDLSemanticError(
            f"{_where(source, text, str(atom), context)}: {message} in {context}"
        )
    else:
        expected = domain.predicates[atom.predicate]
    if len(atom.terms) != len(expected):
        raise PDDLSemanticError(
            f"{_where(source, text, str(atom), context)}: {atom} in {context}: predicate "
            f"{atom.predicate} takes {len(expected)} arguments, got {len(atom.terms)}"
        )
    for term, want in zip(atom.terms, expected, strict=True):
        if term not in term_types:
            kind = "variable" if term.startswith("?") else "object"
            message = _unknown(kind, term, [t for t in term_types if t[0] != "?"] or ["none"])
            raise PDDLSemanticError(
                f"{_where(source, text, str(atom), context)}: {message} in {context}"
            )
        have = term_types[term]
        if not (domain.is_subtype(have, want) or domain.is_subtype(want, have)):
            raise PDDLSemanticError(
                f"{_where(source, text, str(atom), context)}: {atom} in {context}: "
                f"{term} is a {have}, but {atom.predicate} expects a {want}"
            )


def _check_type(domain: Domain, name: str, type_name: str, where: tuple[str, str, str]) -> None:
    """Check that ``type_name`` is declared."""
    if type_name != "object" and type_name not in domain.types:
        source, text, context = where
        message = _unknown("type", type_name, list(domain.types) or ["object"])
        raise PDDLSemanticError(
            f"{_where(source, text, type_name, context)}: {message} for {name} in {context}"
        )


def validate_domain(domain: Domain, text: str) -> None:
    """Check every action of ``domain`` against its predicates, types and constants.

    Raises:
        PDDLSemanticError: The first inconsistency found, with file and line.

    """
    for const, type_name in domain.constants.items():
        _check_type(domain, const, type_name, (domain.source, text, ":constants"))
    for pred, arg_types in domain.predicates.items():
        for type_name in arg_types:
            _check_type(domain, pred, type_name, (domain.source, text, ":predicates"))
    for action in domain.actions:
        context = f":action {action.name}"
        where = (domain.source, text, context)
        term_types = dict(domain.constants)
        for var, type_name in action.parameters:
            _check_type(domain, var, type_name, where)
            term_types[var] = type_name
        for lit in action.precondition:
            negated_fluent = not lit.positive and lit.atom.predicate != EQUALITY
            if negated_fluent and "negative-preconditions" not in domain.requirements:
                raise PDDLSemanticError(
                    f"{_where(domain.source, text, 'not', context)}: {context}: negative "
                    f"precondition (not {lit.atom}) needs the :negative-preconditions requirement"
                )
            _check_atom(domain, lit.atom, term_types, where)
        for atom in (*action.add_effects, *action.del_effects):
            _check_atom(domain, atom, term_types, (domain.source, text, context + " :effect"))


def validate_problem(domain: Domain, problem: Problem, text: str) -> None:
    """Check the problem's objects, init and goal against the domain.

    Raises:
        PDDLSemanticError: The first inconsistency found, with file and line.

    """
    source = problem.source
    for obj, type_name in problem.objects.items():
        _check_type(domain, obj, type_name, (source, text, ":objects"))
    term_types = {**domain.constants, **problem.objects}
    for atom in sorted(problem.init, key=str):
        if atom.predicate == EQUALITY:
            raise PDDLSemanticError(f"{source}: :init cannot state an equality ({atom})")
        _check_atom(domain, atom, term_types, (source, text, ":init"))
    for lit in problem.goal:
        negated_fluent = not lit.positive and lit.atom.predicate != EQUALITY
        if negated_fluent and "negative-preconditions" not in domain.requirements:
            raise PDDLSemanticError(
                f"{_where(source, text, str(lit.atom), ':goal')}: :goal: negative goal "
                f"(not {lit.atom}) needs the :negative-preconditions requirement"
            )
        _check_atom(domain, lit.atom, term_types, (source, text, ":goal"))
