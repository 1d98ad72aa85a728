"""Ground a parsed domain and problem into a STRIPS :class:`~planner.task.Task`.

Steps: static predicates (never in an effect) are evaluated against the initial state while
parameters are bound, so their instances never become facts; relaxed reachability from the
initial state drops operators that can never apply; backward relevance analysis drops effects
on facts that no goal depends on (and operators left without effects); finally facts no
operator changes are eliminated from preconditions and goals.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

from toolsmith.planner.errors import GroundingError
from toolsmith.planner.pddl.model import EQUALITY, ActionSchema, Atom, Domain, Literal, Problem
from toolsmith.planner.task import Operator, Task
from toolsmith.planner.time_limit import TimeLimit

logger = logging.getLogger(__name__)

GroundAtom = tuple[str, tuple[str, ...]]

POLL_EVERY = 1024
"""Grounding steps between two looks at the clock."""


class _Progress:
    """Counts grounding's work and looks at the time limit every :data:`POLL_EVERY` steps.

    Attributes:
        bindings: Parameter bindings tried while instantiating the schemas.
        operators: Operators instantiated.
    """

    def __init__(self, limit: TimeLimit | None) -> None:
        self.limit = limit
        self.bindings = 0
        self.operators = 0
        self._steps = 0

    def step(self) -> None:
        """Count one step of work; past the limit, raise TimeLimitReached."""
        self._steps += 1
        if self.limit is not None and self._steps % POLL_EVERY == 0:
            self.check()

    def check(self) -> None:
        """Raise TimeLimitReached if the limit has passed, with what was done."""
        if self.limit is not None:
            counts = {"bindings tried": self.bindings, "operators instantiated": self.operators}
            self.limit.check("grounding", counts)


@dataclass(frozen=True, slots=True)
class _LiftedOperator:
    """An operator with ground atoms, before facts are numbered."""

    name: str
    args: tuple[str, ...]
    pre: tuple[GroundAtom, ...]
    neg: tuple[GroundAtom, ...]
    add: tuple[GroundAtom, ...]
    delete: tuple[GroundAtom, ...]


def _objects_by_type(domain: Domain, problem: Problem) -> dict[str, list[str]]:
    """Map every type to the objects and constants of that type or a subtype, in order."""
    everything = {**domain.constants, **problem.objects}
    result: dict[str, list[str]] = {}
    for type_name in ("object", *domain.types):
        result[type_name] = [o for o, t in everything.items() if domain.is_subtype(t, type_name)]
    return result


def _bind(atom: Atom, binding: Mapping[str, str]) -> GroundAtom:
    """Return the ground atom of ``atom`` under ``binding`` (constants stay as they are)."""
    return atom.predicate, tuple(binding.get(t, t) for t in atom.terms)


def _static_checks(schema: ActionSchema, static: frozenset[str]) -> list[list[Literal]]:
    """Group the schema's static and equality literals by the parameter that completes them."""
    position = {var: i for i, (var, _) in enumerate(schema.parameters)}
    checks: list[list[Literal]] = [[] for _ in range(len(schema.parameters) + 1)]
    for lit in schema.precondition:
        if lit.atom.predicate in static or lit.atom.predicate == EQUALITY:
            last = max((position[t] + 1 for t in lit.atom.terms if t in position), default=0)
            checks[last].append(lit)
    return checks


def _holds(lit: Literal, binding: Mapping[str, str], init: frozenset[GroundAtom]) -> bool:
    """Evaluate a static or equality literal under a complete binding of its terms."""
    if lit.atom.predicate == EQUALITY:
        left, right = (binding.get(t, t) for t in lit.atom.terms)
        return (left == right) == lit.positive
    return (_bind(lit.atom, binding) in init) == lit.positive


def _assignments(
    schema: ActionSchema,
    objects: Mapping[str, Sequence[str]],
    checks: list[list[Literal]],
    init: frozenset[GroundAtom],
    progress: _Progress,
) -> Iterator[dict[str, str]]:
    """Yield every parameter binding that satisfies the static preconditions."""
    params = schema.parameters
    binding: dict[str, str] = {}
    if not all(_holds(lit, binding, init) for lit in checks[0]):
        return

    def extend(i: int) -> Iterator[dict[str, str]]:
        if i == len(params):
            yield dict(binding)
            return
        var, type_name = params[i]
        for obj in objects.get(type_name, ()):
            progress.bindings += 1
            progress.step()
            binding[var] = obj
            if all(_holds(lit, binding, init) for lit in checks[i + 1]):
                yield from extend(i + 1)
        binding.pop(var, None)

    yield from extend(0)


def _instantiate(
    domain: Domain,
    problem: Problem,
    static: frozenset[str],
    init: frozenset[GroundAtom],
    progress: _Progress,
) -> list[_LiftedOperator]:
    """Ground every action schema, evaluating static preconditions on the fly."""
    objects = _objects_by_type(domain, problem)
    operators = []
    for schema in domain.actions:
        checks = _static_checks(schema, static)
        fluent = [
            lit
            for lit in schema.precondition
            if lit.atom.predicate not in static and lit.atom.predicate != EQUALITY
        ]
        for binding in _assignments(schema, objects, checks, init, progress):
            progress.operators += 1
            operators.append(
                _LiftedOperator(
                    name=schema.name,
                    args=tuple(binding[var] for var, _ in schema.parameters),
                    pre=tuple(_bind(lit.atom, binding) for lit in fluent if lit.positive),
                    neg=tuple(_bind(lit.atom, binding) for lit in fluent if not lit.positive),
                    add=tuple(_bind(a, binding) for a in schema.add_effects),
                    delete=tuple(_bind(a, binding) for a in schema.del_effects),
                )
            )
    return operators


def _reachable(
    operators: list[_LiftedOperator], init: frozenset[GroundAtom], progress: _Progress
) -> tuple[list[_LiftedOperator], set[GroundAtom]]:
    """Return the operators applicable in the delete relaxation and the facts they reach."""
    reached: set[GroundAtom] = set(init)
    waiting: dict[GroundAtom, list[int]] = {}
    missing = [0] * len(operators)
    queue: list[int] = []
    for i, op in enumerate(operators):
        progress.step()
        needed = {a for a in op.pre if a not in reached}
        missing[i] = len(needed)
        for atom in needed:
            waiting.setdefault(atom, []).append(i)
        if not needed:
            queue.append(i)
    done = [False] * len(operators)
    while queue:
        progress.step()
        i = queue.pop()
        if done[i]:
            continue
        done[i] = True
        for atom in operators[i].add:
            if atom not in reached:
                reached.add(atom)
                for j in waiting.pop(atom, ()):
                    missing[j] -= 1
                    if missing[j] == 0:
                        queue.append(j)
    return [op for i, op in enumerate(operators) if done[i]], reached


def _relevant(
    operators: list[_LiftedOperator], goals: list[GroundAtom], progress: _Progress
) -> list[_LiftedOperator]:
    """Restrict effects to facts a goal depends on; drop operators with no effect left.

    A fact is relevant if it is a goal or a precondition of an operator with a relevant effect.
    """
    relevant = set(goals)
    changed = True
    while changed:
        changed = False
        for op in operators:
            progress.step()
            if any(a in relevant for a in op.add) or any(a in relevant for a in op.delete):
                needed = [a for a in (*op.pre, *op.neg) if a not in relevant]
                if needed:
                    relevant.update(needed)
                    changed = True
    kept = []
    for op in operators:
        add = tuple(a for a in op.add if a in relevant)
        delete = tuple(a for a in op.delete if a in relevant)
        if add or delete:
            kept.append(_LiftedOperator(op.name, op.args, op.pre, op.neg, add, delete))
    return kept


def ground(
    domain: Domain, problem: Problem, relevance: bool = True, limit: TimeLimit | None = None
) -> Task:
    """Ground ``problem`` over ``domain`` into a pruned STRIPS task.

    Args:
        domain: The parsed domain.
        problem: The parsed problem of that domain.
        relevance: Apply backward relevance analysis (removes facts and operators that cannot
            matter for the goal; plans stay valid for the unpruned task).
        limit: A time limit, looked at every :data:`POLL_EVERY` steps of every loop.

    Returns:
        The grounded task; its facts are the ones some reachable operator changes, plus goals.

    Raises:
        GroundingError: The problem belongs to another domain.
        TimeLimitReached: ``limit`` passed before grounding finished (with the bindings tried
            and operators instantiated so far).

    """
    if problem.domain_name != domain.name:
        raise GroundingError(f"{problem.source}: problem is for domain {problem.domain_name!r}")
    static = frozenset(domain.predicates) - {
        a.predicate for s in domain.actions for a in (*s.add_effects, *s.del_effects)
    }
    init = frozenset((a.predicate, a.terms) for a in problem.init)
    progress = _Progress(limit)
    progress.check()
    operators, reached = _reachable(
        _instantiate(domain, problem, static, init, progress), init, progress
    )
    goal_true = [(lit.atom.predicate, lit.atom.terms) for lit in problem.goal if lit.positive]
    goal_false = [(lit.atom.predicate, lit.atom.terms) for lit in problem.goal if not lit.positive]
    if relevance:
        operators = _relevant(operators, goal_true + goal_false, progress)
    progress.check()
    changed = {a for op in operators for a in (*op.add, *op.delete)}
    return _number(problem.name, operators, init, changed, reached, goal_true, goal_false)


def _number(
    name: str,
    operators: list[_LiftedOperator],
    init: frozenset[GroundAtom],
    changed: set[GroundAtom],
    reached: set[GroundAtom],
    goal_true: list[GroundAtom],
    goal_false: list[GroundAtom],
) -> Task:
    """Build the :class:`Task`: number the changing facts, eliminate the unchanged ones."""
    index: dict[GroundAtom, int] = {}

    def fact(atom: GroundAtom) -> int:
        return index.setdefault(atom, len(index))

    grounded: list[Operator] = []
    for op in operators:
        # A negative precondition on a fact that is true initially and never changes can't hold.
        if any(a in init and a not in changed for a in op.neg):
            continue
        grounded.append(
            Operator(
                name=op.name,
                args=op.args,
                pre=tuple(sorted({fact(a) for a in op.pre if a in changed})),
                neg=tuple(sorted({fact(a) for a in op.neg if a in changed})),
                add=tuple(sorted({fact(a) for a in op.add})),
                delete=tuple(sorted({fact(a) for a in op.delete if a not in op.add})),
            )
        )
    goals = {fact(a) for a in goal_true if a in changed or a not in init}
    goals_false = {fact(a) for a in goal_false if a in changed or a in init}
    for atom in init:
        if atom in index:
            continue
        if atom in changed:
            fact(atom)
    texts = [""] * len(index)
    for atom, i in index.items():
        texts[i] = "(" + " ".join((atom[0], *atom[1])) + ")"
    unreachable = [a for a in goal_true if a not in reached]
    if unreachable:
        logger.info("goal facts unreachable even in the relaxation: %s", unreachable)
    return Task(
        name=name,
        facts=tuple(texts),
        init=frozenset(index[a] for a in init if a in index),
        goals=frozenset(goals),
        goals_false=frozenset(goals_false),
        operators=tuple(grounded),
    )
