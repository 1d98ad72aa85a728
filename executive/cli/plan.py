"""``toolsmith plan``: plan one PDDL task with Feature Guided Search and print the plan."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from toolsmith.executive.cli.options import HEURISTIC_NAMES, SEARCH_NAMES, Subcommands, add_command

if TYPE_CHECKING:
    from toolsmith.planner.planning import SearchConfig
    from toolsmith.planner.replanning import FeatureGuidedPlanner
    from toolsmith.planner.time_limit import TimeLimit, TimeLimitReached


def register(commands: Subcommands) -> None:
    """Add ``toolsmith plan``.

    Args:
        commands: The top-level subparsers.
    """
    p = add_command(
        commands,
        "plan",
        help="plan a PDDL task with FGS and print the validated plan",
        description="Parse, ground and search a PDDL task; print the plan (validated by replay) "
        "and search statistics. With no DOMAIN/PROBLEM it plans the embedded default: a "
        "fried-eggs task whose spatula must be built from ten objects, scored by a shipped "
        "example table.",
        epilog="example: toolsmith plan ../shared/data/robogyver/pddl/cooking/domain.pddl "
        "../shared/data/robogyver/pddl/cooking/flip/task01.pddl "
        "--scores ../shared/data/robogyver/scores --set ../shared/data/examples/flip_example.json",
    )
    p.add_argument("domain", nargs="?", help="domain file (default: the embedded cooking domain)")
    p.add_argument("problem", nargs="?", help="problem file (default: the embedded eggs task)")
    p.add_argument("--search", choices=SEARCH_NAMES, default="astar", help="search")
    p.add_argument(
        "--heuristic", choices=HEURISTIC_NAMES, default="lmcount", help="heuristic (ucs ignores it)"
    )
    p.add_argument("--weight", type=float, default=5.0, help="weight w of wastar")
    _guidance_options(p)
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(handler=plan_command, simulator=False)


def _guidance_options(p: argparse.ArgumentParser) -> None:
    """Add the options of the feature score, the sensors' trust and the time limit."""
    p.add_argument(
        "--scores",
        metavar="DIR",
        help="score tables (shape.csv, material_class.csv, pierce.csv, grasp.csv, "
        "magnets.csv) for the feature score (default: the shipped example table when no "
        "DOMAIN/PROBLEM is given, else none: plain planning)",
    )
    p.add_argument(
        "--set",
        metavar="MANIFEST",
        dest="scene_set",
        help="scene-set manifest binding obj0..obj9 to real objects (default: the shipped "
        "example with the embedded task, else none)",
    )
    p.add_argument("--no-phi", action="store_true", help="plain planning, no feature score")
    p.add_argument(
        "--no-escalate",
        action="store_true",
        help="never drop trust in the sensors (no search of rejected constructions)",
    )
    p.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="S",
        help="wall-clock limit in seconds of parsing, grounding and search together "
        "(default: none)",
    )


def _plan_inputs(args: argparse.Namespace) -> tuple[Path, Path, Path | None, Path | None]:
    """Return domain, problem, scores and manifest paths, filling in the embedded default.

    Raises:
        PlannerError: Only one of DOMAIN and PROBLEM, or ``--set`` without ``--scores``.
    """
    from toolsmith.planner.data import DEFAULT_DOMAIN, DEFAULT_PROBLEM, DEFAULT_SCORES, DEFAULT_SET
    from toolsmith.planner.errors import PlannerError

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
    """Plan one task and print the validated plan; exit 0 when solved, 1 when not.

    A time limit that passes while parsing or grounding is a timeout, as one in the search.
    """
    from toolsmith.planner.time_limit import TimeLimit, TimeLimitReached

    limit = TimeLimit(args.time_limit)
    try:
        report = _plan_report(args, limit)
    except TimeLimitReached as reached:
        report = _timeout_report(args, reached)
    if args.json:
        print(json.dumps(finite_json(report), indent=1, allow_nan=False, default=str))
    else:
        _print_plan(report)
    return 0 if report["plan"] is not None else 1


def _planner(
    args: argparse.Namespace, limit: TimeLimit
) -> tuple[FeatureGuidedPlanner, SearchConfig, Path, Path, bool]:
    """Parse and ground the task and return the planner, its config, the paths and whether phi.

    The search gets the time ``limit`` leaves after parsing and grounding.

    Raises:
        PlannerError: Bad inputs or options (the CLI exits 2).
        TimeLimitReached: The limit passed while parsing or grounding.
    """
    from toolsmith.planner.grounding import ground
    from toolsmith.planner.pddl.parsing import parse_domain, parse_problem
    from toolsmith.planner.planning import SearchConfig
    from toolsmith.planner.replanning import FeatureGuidedPlanner

    domain_path, problem_path, scores_path, set_path = _plan_inputs(args)
    SearchConfig(args.search, args.heuristic, args.weight)  # bad options fail before parsing
    domain = parse_domain(domain_path, limit)
    task = ground(domain, parse_problem(problem_path, domain, limit), limit=limit)
    use_phi = scores_path is not None and not args.no_phi
    config = SearchConfig(args.search, args.heuristic, args.weight, use_phi, limit.remaining())
    scores = binding = None
    if use_phi and scores_path is not None:
        from toolsmith.planner.score_table import TableScoreSource

        scores = TableScoreSource(scores_path)
    if set_path is not None:
        from toolsmith.planner.scene_sets import (
            check_scene_for_task,
            check_scene_scores,
            load_scene_set,
        )

        scene = load_scene_set(set_path)
        check_scene_for_task(scene, task, f"the task {problem_path.name}")
        if scores is not None:
            check_scene_scores(scene, scores)
        binding = scene.binding
    planner = FeatureGuidedPlanner(task, config, scores, binding, escalate=not args.no_escalate)
    return planner, config, domain_path, problem_path, use_phi


def _timeout_report(args: argparse.Namespace, reached: TimeLimitReached) -> dict[str, Any]:
    """Return the report of a plan call whose time ran out before the search began."""
    domain_path, problem_path, scores_path, _ = _plan_inputs(args)
    search = args.search
    return {
        "status": "timeout",
        "domain": str(domain_path),
        "problem": str(problem_path),
        "search": search,
        "heuristic": "blind" if search == "ucs" else args.heuristic,
        "feature_score": scores_path is not None and not args.no_phi,
        "trust": True,
        "plan": None,
        "cost": None,
        "phi": None,
        "construction": None,
        "expanded": 0,
        "generated": 0,
        "evaluated": 0,
        "seconds": round(reached.seconds, 6),
        "stopped": {"stage": reached.stage, "limit_s": reached.limit_s, **reached.counts},
        "message": str(reached),
    }


def _plan_report(args: argparse.Namespace, limit: TimeLimit) -> dict[str, Any]:
    """Plan once and return the report that ``plan`` prints (as text or JSON)."""
    planner, config, domain_path, problem_path, use_phi = _planner(args, limit)
    attempt = planner.next_plan()
    result = attempt.result
    name = planner.real_name
    plan = result.plan
    report: dict[str, Any] = {
        "status": result.status.value,
        "domain": str(domain_path),
        "problem": str(problem_path),
        "search": config.search,
        "heuristic": config.heuristic_name,
        "feature_score": use_phi,
        "trust": attempt.trust,
        "plan": [_named(op.name, op.args, name) for op in plan.operators] if plan else None,
        "cost": plan.cost if plan else None,
        "phi": attempt.phi,
        "construction": None,
        "expanded": result.expanded,
        "generated": result.generated,
        "evaluated": result.evaluated,
        "seconds": round(result.seconds, 6),
    }
    built = attempt.construction
    if built is not None and plan is not None:
        report["construction"] = {
            "tool": built.tool,
            "action_part": built.action_part,
            "handle": built.handle,
            "breakdown": dict(attempt.candidate.breakdown) if attempt.candidate else None,
        }
    return report


def _named(action: str, args: tuple[str, ...], name: Any) -> str:
    """Return a plan step with planning symbols replaced by real object names."""
    return "(" + " ".join((action, *(name(a) for a in args))) + ")"


def finite_json(value: Any) -> Any:
    """Return ``value`` with every non-finite float replaced by a string, for valid JSON.

    JSON has no infinity or NaN, and ``json.dumps`` writes them as ``Infinity`` / ``NaN``
    without calling ``default``, so they are converted before dumping: ``-inf`` becomes the
    string ``"-inf"``, ``nan`` the string ``"nan"``. Dicts, lists and tuples are walked.

    Args:
        value: A JSON-like value (dicts, lists, tuples, strings, numbers, None).

    Returns:
        The same structure (tuples as lists) with only finite numbers.
    """
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {key: finite_json(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [finite_json(item) for item in value]
    return value


def _print_plan(report: dict[str, Any]) -> None:
    """Print a plan report as plain text."""
    if report["plan"] is None:
        if "message" in report:
            print(f"no plan ({report['status']}): {report['message']}")
            return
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
    from toolsmith.planner.construction import trust_words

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
