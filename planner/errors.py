"""Errors raised by the planner package.

Every error carries a message that names the file (and line, where known) and what was expected,
so the CLI can print it as one line and exit with code 2.
"""

from __future__ import annotations


class PlannerError(Exception):
    """Base class of every error the planner raises on bad input."""


class PDDLSyntaxError(PlannerError):
    """The PDDL text does not follow the grammar (unbalanced parentheses, a bad token, ...)."""


class PDDLSemanticError(PlannerError):
    """The PDDL parses but is inconsistent: unknown name, arity, type or requirement."""


class GroundingError(PlannerError):
    """The task cannot be grounded (for example an empty goal or a missing object binding)."""


class ScoreError(PlannerError):
    """A score table or scene-set manifest is malformed or lacks an object."""
