"""The plan subtree: one behaviour per plan step, gated by "is this plan still current?"."""

from __future__ import annotations

import py_trees

from toolsmith.executive.behaviours.actions import (
    ApplySymbolicStep,
    IsPlanCurrent,
    RunSkillStep,
    retry_suffix,
)
from toolsmith.executive.behaviours.records import CurrentPlan
from toolsmith.executive.plan_mapping import SYMBOLIC


def plan_name(n: int, retry: int = 0) -> str:
    """Return the name of plan ``n``'s subtree (on its ``retry``-th try)."""
    return f"Plan {n}{retry_suffix(retry)}"


def create_plan_tree(plan: CurrentPlan) -> py_trees.behaviour.Behaviour:
    """Return the subtree that runs ``plan``: a memory sequence of its steps after the gate.

    Joins and uses run physically (:class:`RunSkillStep`); other steps are applied to the
    believed state (:class:`ApplySymbolicStep`). Behaviour names carry the attempt number (and
    the retry), so they stay unique when the subtree is swapped for the next plan's.
    """
    children: list[py_trees.behaviour.Behaviour] = [
        IsPlanCurrent(plan.n, plan.retry, plan.publication)
    ]
    last = len(plan.steps)
    for position, step in enumerate(plan.steps, start=1):
        kind = ApplySymbolicStep if step.kind == SYMBOLIC else RunSkillStep
        children.append(kind(plan.n, position, step, position == last, plan.retry))
    name = plan_name(plan.n, plan.retry)
    return py_trees.composites.Sequence(name, memory=True, children=children)
