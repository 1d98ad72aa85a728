"""The run's tree: a Parallel of the data branch and the task's priority selector.

::

    Toolsmith (Parallel: success on all, synchronised)
    ├── Gather data (Sequence): Perceive scene, Scan objects, Score objects
    └── Do the task (Sequence)
        ├── Run until done (Selector, priorities)
        │   ├── Abort requested? / Run timed out? / Budget spent? / Goal reached? /
        │   │   No candidate left?                       (guards: SUCCESS ends the run)
        │   ├── the current plan                         (swapped in: No plan yet, Plan 1, ...)
        │   ├── Plan or repair                           (search, review; after a failure:
        │   │                                             release, home, record, replan)
        │   └── Idle                                     (waiting for the data)
        └── Task done?                                   (the verdict: goal holds or not)

The data branch succeeds once and is then skipped (the Parallel is synchronised); the selector
keeps running until a guard fires or a plan completes, and "Task done?" turns that into the
run's SUCCESS or FAILURE.
"""

from __future__ import annotations

import py_trees

from toolsmith.executive.behaviours.guards import (
    Idle,
    IsAbortRequested,
    IsBudgetSpent,
    IsExhausted,
    IsGoalReached,
    IsRunTimedOut,
    IsTaskDone,
)
from toolsmith.executive.behaviours.perceive import PerceiveScene, ScanObjects
from toolsmith.executive.behaviours.planning import PlanOrRepair
from toolsmith.executive.behaviours.score import ScoreObjects

ROOT_NAME = "Toolsmith"
SELECTOR_NAME = "Run until done"
NO_PLAN_NAME = "No plan yet"
PLAN_SLOT = 5
"""Index of the current plan in the selector (after the five guards)."""


def create_gather_tree() -> py_trees.behaviour.Behaviour:
    """Return the data branch: camera to objects, spectrometer scans, live feature scores."""
    return py_trees.composites.Sequence(
        "Gather data",
        memory=True,
        children=[PerceiveScene(), ScanObjects(), ScoreObjects()],
    )


def create_no_plan() -> py_trees.behaviour.Behaviour:
    """Return the placeholder of the plan slot before the first plan (always FAILURE)."""
    return py_trees.behaviours.Failure(NO_PLAN_NAME)


def create_task_tree() -> py_trees.behaviour.Behaviour:
    """Return the task branch: the guarded priority selector, then the verdict."""
    selector = py_trees.composites.Selector(
        SELECTOR_NAME,
        memory=False,
        children=[
            IsAbortRequested(),
            IsRunTimedOut(),
            IsBudgetSpent(),
            IsGoalReached(),
            IsExhausted(),
            create_no_plan(),
            PlanOrRepair(),
            Idle(),
        ],
    )
    return py_trees.composites.Sequence(
        "Do the task", memory=False, children=[selector, IsTaskDone()]
    )


def create_run_tree() -> py_trees.behaviour.Behaviour:
    """Return the root of a run: the data branch and the task branch in parallel."""
    policy = py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=True)
    return py_trees.composites.Parallel(
        ROOT_NAME, policy=policy, children=[create_gather_tree(), create_task_tree()]
    )


def find_selector(root: py_trees.behaviour.Behaviour) -> py_trees.composites.Selector:
    """Return the task's priority selector in a run tree.

    Raises:
        ValueError: The tree has none.
    """
    for node in root.iterate():
        if isinstance(node, py_trees.composites.Selector) and node.name == SELECTOR_NAME:
            return node
    raise ValueError(f"no {SELECTOR_NAME!r} selector in the tree {root.name!r}")
