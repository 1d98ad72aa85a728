"""Parsed PDDL, as immutable values: the domain, the problem and their parts.

These are toolsmith's own types, built by :mod:`planner.pddl.parsing` from what the ``pddl`` library
reads, and validated there against each other (predicates, arities, types, objects).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from toolsmith.planner.errors import PDDLSemanticError

OBJECT = "object"
EQUALITY = "="


@dataclass(frozen=True, slots=True)
class Atom:
    """A predicate applied to terms; a term starting with ``?`` is a variable.

    Attributes:
        predicate: The predicate's name (``=`` for equality).
        terms: Variables (``?x``) or object/constant names.

    """

    predicate: str
    terms: tuple[str, ...]

    def __str__(self) -> str:
        """Return the atom in PDDL syntax, e.g. ``(in eggs pan)``."""
        return "(" + " ".join((self.predicate, *self.terms)) + ")"


@dataclass(frozen=True, slots=True)
class Literal:
    """An atom or its negation.

    Attributes:
        atom: The atom.
        positive: False for ``(not atom)``.

    """

    atom: Atom
    positive: bool = True


@dataclass(frozen=True, slots=True)
class ActionSchema:
    """A lifted STRIPS action.

    Attributes:
        name: The action's name.
        parameters: ``(variable, type)`` pairs in declaration order.
        precondition: A conjunction of literals (equality allowed).
        add_effects: Atoms the action makes true.
        del_effects: Atoms the action makes false.

    """

    name: str
    parameters: tuple[tuple[str, str], ...]
    precondition: tuple[Literal, ...]
    add_effects: tuple[Atom, ...]
    del_effects: tuple[Atom, ...]

    def __post_init__(self) -> None:
        """Check that every variable used is a parameter."""
        known = {var for var, _ in self.parameters}
        atoms = [lit.atom for lit in self.precondition] + [*self.add_effects, *self.del_effects]
        for atom in atoms:
            for term in atom.terms:
                if term.startswith("?") and term not in known:
                    raise PDDLSemanticError(
                        f"action {self.name}: variable {term} in {atom} is not a parameter"
                    )


@dataclass(frozen=True)
class Domain:
    """A parsed planning domain.

    Attributes:
        name: The domain's name.
        requirements: Requirement flags without the colon, e.g. ``{"typing"}``.
        types: Type -> parent type; every chain ends at ``object``.
        constants: Constant -> its type, in declaration order.
        predicates: Predicate -> the types of its arguments.
        actions: The action schemas in file order.
        source: The file the domain was read from.

    """

    name: str
    requirements: frozenset[str]
    types: Mapping[str, str]
    constants: Mapping[str, str]
    predicates: Mapping[str, tuple[str, ...]]
    actions: tuple[ActionSchema, ...]
    source: str = "<domain>"

    def __post_init__(self) -> None:
        """Check that every type's ancestry reaches ``object`` without a cycle."""
        for start in self.types:
            seen = {start}
            current = self.types[start]
            while current != OBJECT:
                if current not in self.types:
                    raise PDDLSemanticError(f"{self.source}: type {start} has unknown parent")
                if current in seen:
                    raise PDDLSemanticError(f"{self.source}: type cycle through {current}")
                seen.add(current)
                current = self.types[current]

    def is_subtype(self, child: str, ancestor: str) -> bool:
        """Return whether type ``child`` is ``ancestor`` or derives from it."""
        current = child
        while True:
            if current == ancestor or ancestor == OBJECT:
                return True
            if current == OBJECT or current not in self.types:
                return False
            current = self.types[current]

    def action(self, name: str) -> ActionSchema:
        """Return the action schema called ``name``.

        Raises:
            PDDLSemanticError: No action has that name.

        """
        for schema in self.actions:
            if schema.name == name:
                return schema
        known = ", ".join(a.name for a in self.actions)
        raise PDDLSemanticError(f"{self.source}: unknown action {name!r} (known: {known})")


@dataclass(frozen=True)
class Problem:
    """A parsed planning problem.

    Attributes:
        name: The problem's name.
        domain_name: The domain it declares.
        objects: Object -> its type, in natural name order.
        init: Atoms true initially (ground).
        goal: A conjunction of ground literals; never empty.
        source: The file the problem was read from.

    """

    name: str
    domain_name: str
    objects: Mapping[str, str]
    init: frozenset[Atom]
    goal: tuple[Literal, ...]
    source: str = "<problem>"

    def __post_init__(self) -> None:
        """Check that the goal is not empty."""
        if not self.goal:
            raise PDDLSemanticError(
                f"{self.source}: the goal is empty (expected (:goal (and ...)))"
            )
