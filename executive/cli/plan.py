"""What each ``toolsmith`` command does, given its parsed arguments."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from toolsmith.executive.errors import ExecutiveError
from toolsmith.manipulation.errors import ManipulationError
from toolsmith.perception.errors import PerceptionError
from toolsmith.planner.construction import trust_words
from toolsmith.planner.data import DEFAULT_DOMAIN, DEFAULT_PROBLEM, DEFAULT_SCORES, DEFAULT_SET
from toolsmith.planner.errors import PlannerError
from toolsmith.worlds.errors import ScenarioError

WORLD_COMMANDS = {
    "scenarios": "scenarios_command",
    "snapshot": "snapshot_command",
    "try": "try_command",
}
"""Commands of the simulated world -> their function in :mod:`executive.cli.world`."""

PERCEPTION_COMMANDS = {
    "features": "features_command",
    "train": "train_command",
    "score": "score_command",
}
"""Perception commands -> their function in :mod:`executive.cli.perception`."""


def run_command(args: argparse.Namespace) -> int:
    """Dispatch to the command and turn bad input into one line on stderr and exit code 2."""
    try:
        if args.command == "plan":
            return plan_command(args)
        if args.command == "bench" and args.bench_command == "real":
            from toolsmith.executive.cli.bench import bench_real_command

            return bench_real_command(args)
        if args.command == "bench" and args.bench_command == "sets":
            from toolsmith.executive.cli.bench import bench_sets_command

            return bench_sets_command(args)
        if args.command == "bench" and args.bench_command == "sim":
            from toolsmith.executive.cli.bench_sim import bench_sim_command

            return bench_sim_command(args)
        if args.command in WORLD_COMMANDS:
            from toolsmith.executive.cli import world as try_command

            return int(getattr(try_command, WORLD_COMMANDS[args.command])(args))
        if args.command == "run":
            from toolsmith.executive.cli.run import run_command as run

            return run(args)
        if args.command == "tree":
            from toolsmith.executive.cli.tree import tree_command

            return tree_command(args)
        if args.command == "report":
            from toolsmith.executive.cli.report import report_command

            return report_command(args)
        if args.command == "replay":
            from toolsmith.executive.cli.replay import replay_command

            return replay_command(args)
        if args.command == "suite" and args.suite_command == "build":
            from toolsmith.executive.cli.suite import suite_build_command

            return suite_build_command(args)
        if args.command == "suite" and args.suite_command == "faults":
            from toolsmith.executive.cli.suite_faults import suite_faults_command

            return suite_faults_command(args)
        if args.command == "suite" and args.suite_command == "verify":
            from toolsmith.executive.cli.suite_verify import suite_verify_command

            return suite_verify_command(args)
        if args.command in PERCEPTION_COMMANDS:
            from toolsmith.executive.cli import perception as perception_commands

            return int(getattr(perception_commands, PERCEPTION_COMMANDS[args.command])(args))
        raise PlannerError(f"unknown command {args.command!r}")
    except (PlannerError, ScenarioError, ManipulationError, PerceptionError, ExecutiveError) as exc:
        print(f"toolsmith: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("toolsmith: interrupted", file=sys.stderr)
        return 130


def _plan_inputs(args: argparse.Namespace) -> tuple[Path, Path, Path | None, Path | None]:
    """Return domain, problem, scores and manifest paths, filling in the embedded default."""
    if (args.domain is None) != (args.problem is None):
        raise PlannerError("give both DOMAIN and PROBLEM, or neither for the embedded default")
    if args.domain is None:
        scores = Path(args.scores) if args.scores else DEFAULT_SCORES
        scene = Path(args.scene_set) if args.scene_set else DEFAULT_SET
        return DEFAULT_DOMAIN, DEFAULT_PROBLEM, scores, scene
    given_scores = Path(args.scores) if args.scores else None
    given_scene = Path(args.scene_set) if args.scene_set else None
    if given_scene is not None and given_scores is None:
        raise PlannerError("--set needs --scores DIR (the manifest binds objects to score rows)")
    return Path(args.domain), Path(args.problem), given_scores, given_scene


def plan_command(args: argparse.Namespace) -> int:
    """Plan one task and print the validated plan; exit 0 when solved, 1 when not."""
    from toolsmith.planner.grounding import ground
    from toolsmith.planner.pddl.parsing import parse_domain, parse_problem
    from toolsmith.planner.planning import SearchConfig
    from toolsmith.planner.replanning import FeatureGuidedPlanner

    domain_path, problem_path, scores_path, set_path = _plan_inputs(args)
    domain = parse_domain(domain_path)
    task = ground(domain, parse_problem(problem_path, domain))
    use_phi = scores_path is not None and not args.no_phi
    config = SearchConfig(args.search, args.heuristic, args.weight, use_phi, args.time_limit)
    scores = binding = None
    if use_phi and scores_path is not None:
        from toolsmith.planner.score_table import TableScoreSource

        scores = TableScoreSource(scores_path)
    if set_path is not None:
        from toolsmith.planner.scene_sets import load_scene_set

        binding = load_scene_set(set_path).binding
    planner = FeatureGuidedPlanner(task, config, scores, binding, escalate=not args.no_escalate)
    attempt = planner.next_plan()
    result = attempt.result
    name = planner.real_name
    report: dict[str, Any] = {
        "status": result.status.value,
        "domain": str(domain_path),
        "problem": str(problem_path),
        "search": config.search,
        "heuristic": config.heuristic_name,
        "feature_score": use_phi,
        "trust": attempt.trust,
        "plan": [_named(op.name, op.args, name) for op in result.plan.operators]
        if result.plan
        else None,
        "cost": result.plan.cost if result.plan else None,
        "phi": attempt.phi,
        "construction": None,
        "expanded": result.expanded,
        "generated": result.generated,
        "evaluated": result.evaluated,
        "seconds": round(result.seconds, 6),
    }
    built = attempt.construction
    if built is not None and result.plan is not None:
        report["construction"] = {
            "tool": built.tool,
            "action_part": built.action_part,
            "handle": built.handle,
            "breakdown": dict(attempt.candidate.breakdown) if attempt.candidate else None,
        }
    if args.json:
        print(json.dumps(report, indent=1, default=_json_number))
    else:
        _print_plan(report)
    return 0 if result.plan is not None else 1


def _named(action: str, args: tuple[str, ...], name: Any) -> str:
    """Return a plan step with planning symbols replaced by real object names."""
    return "(" + " ".join((action, *(name(a) for a in args))) + ")"


def _json_number(value: object) -> object:
    """JSON has no infinity: write it as a string."""
    return str(value)


def _print_plan(report: dict[str, Any]) -> None:
    """Print a plan report as plain text."""
    if report["plan"] is None:
        print(
            f"no plan ({report['status']}): {report['expanded']} nodes expanded, "
            f"{report['seconds']:.3f} s"
        )
        return
    guidance = "feature score" if report["feature_score"] else "no feature score"
    print(
        f"plan: {len(report['plan'])} steps, cost {report['cost']:g} "
        f"({report['search']} + {report['heuristic']}, {guidance})"
    )
    for i, step in enumerate(report["plan"], start=1):
        print(f"  {i:2d}. {step}")
    construction = report["construction"]
    if construction:
        phi = report["phi"]
        score = f", phi {phi:.3f}" if phi is not None else ""
        trust = trust_words(report["trust"])
        print(
            f"construction: {construction['tool']} from action part {construction['action_part']} "
            f"and handle {construction['handle']}{score} ({trust})"
        )
    print(
        f"search: {report['expanded']} expanded, {report['generated']} generated, "
        f"{report['evaluated']} evaluated, {report['seconds']:.3f} s"
    )
