"""``toolsmith tree``: draw the run tree (ASCII or Graphviz dot) without a simulator.

With a scenario, the plan slot holds the subtree of a plan that builds the scenario's intended
construction (its ``truth``), grounded from its PDDL; without one, the slot's placeholder.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import py_trees

from toolsmith.executive.errors import ExecutiveError
from toolsmith.planner.construction import Construction


def example_plan_tree(scenario_name: str) -> py_trees.behaviour.Behaviour:
    """Return the run tree with a plan for ``scenario_name``'s intended construction.

    Raises:
        ExecutiveError: The scenario names no intended construction.
        ScenarioError: An unknown scenario.
    """
    from toolsmith.executive.behaviours.records import CurrentPlan
    from toolsmith.executive.plan_mapping import construction_index, map_step, replace_construction
    from toolsmith.executive.scenario_task import ground_scenario
    from toolsmith.executive.trees.plan_tree import create_plan_tree
    from toolsmith.executive.trees.run_tree import PLAN_SLOT, create_run_tree, find_selector
    from toolsmith.planner.planning import SearchConfig
    from toolsmith.planner.replanning import FeatureGuidedPlanner
    from toolsmith.worlds.scenario import load_scenario

    scenario = load_scenario(scenario_name)
    if scenario.truth is None:
        raise ExecutiveError(f"{scenario.origin}: no truth construction to draw a plan for")
    grounded = ground_scenario(scenario)
    task = grounded.task
    part = grounded.symbol_of(scenario.truth.action_part)
    handle = grounded.symbol_of(scenario.truth.handle)
    tool = scenario.truth.tool or scenario.task.tool
    op = construction_index(task, tool, part or "", handle or "")
    found = FeatureGuidedPlanner(task, SearchConfig(use_phi=False)).next_plan().result.plan
    if op is None or found is None:
        raise ExecutiveError(f"{scenario.origin}: its task has no plan with its truth")
    indices = replace_construction(task, found.indices, op)
    steps = tuple(map_step(task, i, grounded.binding, grounded.tool) for i in indices)
    built = Construction(tool, scenario.truth.action_part, scenario.truth.handle, True, None)
    root = create_run_tree()
    selector = find_selector(root)
    selector.replace_child(
        selector.children[PLAN_SLOT], create_plan_tree(CurrentPlan(1, steps, op, built))
    )
    return root


def tree_command(args: argparse.Namespace) -> int:
    """Print (or write) the run tree as ASCII art or Graphviz dot."""
    from toolsmith.executive.trees.run_tree import create_run_tree
    from toolsmith.worlds.files import check_output_file, write_atomic

    out = Path(args.out) if args.out else None
    if out is not None:
        check_output_file(out, "--out")
        if not out.parent.is_dir():
            raise ExecutiveError(f"--out: {out.parent}: no such folder")
    root = example_plan_tree(args.scenario) if args.scenario else create_run_tree()
    if args.dot:
        text = str(py_trees.display.dot_tree(root).to_string())
    else:
        text = py_trees.display.ascii_tree(root)
    if out is not None:
        write_atomic(out, text)
        print(f"wrote {out}")
    else:
        print(text)
    return 0
