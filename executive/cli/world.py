"""``toolsmith scenarios``, ``snapshot`` and ``try``: the simulated world from the command line.

The heavy libraries (PyBullet, the world, the skills) are imported inside the commands, so the
planner's commands do not pay for them.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from toolsmith.executive.cli.options import Subcommands, add_command, out_option, seed_option
from toolsmith.worlds.errors import ScenarioError

if TYPE_CHECKING:
    from toolsmith.manipulation.skills.results import SkillResult
    from toolsmith.worlds.object_spec import ObjectSpec
    from toolsmith.worlds.scenario import Scenario


def register(commands: Subcommands) -> None:
    """Add ``toolsmith scenarios``, ``snapshot`` and ``try``.

    Args:
        commands: The top-level subparsers.
    """
    add_command(
        commands,
        "scenarios",
        help="list the built-in simulated scenarios",
        description="List the built-in scenarios: name, domain, task and number of candidate "
        "objects; the default one is marked.",
    ).set_defaults(handler=scenarios_command)
    snapshot = add_command(
        commands,
        "snapshot",
        help="save the camera's RGB and depth views of a scenario as a PNG",
        description="Build the scenario's world and save the fixed RGB-D camera's colour and "
        "depth images side by side (and with --overview a wide view of the whole scene).",
        epilog="example: toolsmith snapshot cooking-flip-eggs --out eggs.png --overview",
        parents=[out_option("FILE.png", "image to write")],
    )
    snapshot.add_argument("scenario", metavar="SCENARIO", help="built-in name or scenario file")
    snapshot.add_argument("--overview", action="store_true", help="add a wide view of the scene")
    snapshot.set_defaults(handler=snapshot_command)
    _try_parser(commands)


def _try_parser(commands: Subcommands) -> None:
    """Add ``toolsmith try``."""
    attempt = add_command(
        commands,
        "try",
        help="make the arm join two objects into a tool and use it on the scenario's task",
        description="Build the scenario's world; the Panda grasps HANDLE, attaches ACTION_PART "
        "to it (pierce, grasp or magnets, as the handle allows) and uses the tool on the "
        "scenario's task. Prints each step's outcome with what was measured. Exit code 0 when "
        "the tool worked, 1 when the join or the use failed, 2 on bad input.",
        epilog="example: toolsmith try woodworking-hit-nail metal_square wood_long_endPoint",
        parents=[seed_option(None, "world seed (default: the scenario's)")],
    )
    attempt.add_argument("scenario", metavar="SCENARIO", help="built-in name or scenario file")
    attempt.add_argument("action_part", metavar="ACTION_PART", help="object that does the work")
    attempt.add_argument("handle", metavar="HANDLE", help="object the arm holds")
    attempt.add_argument("--gui", action="store_true", help="watch in PyBullet's GUI (real time)")
    attempt.add_argument(
        "--use",
        metavar="ACTION",
        default=None,
        help="tool-use action to build and use the tool for; needed when the scenario's task "
        "allows two (fasten: hit or screw, cook: flip or scoop, clean: rake or squeegee; "
        "default: the task's only one)",
    )
    attempt.set_defaults(handler=try_command)


def scenarios_command(args: argparse.Namespace) -> int:
    """List the built-in scenarios: name, domain, task and number of objects; mark the default."""
    from toolsmith.worlds.scenario import DEFAULT_SCENARIO, builtin_scenarios, load_scenario

    print(f"  {'scenario':<26} {'domain':<12} {'task':<9} objects")
    for name, path in builtin_scenarios().items():
        scenario = load_scenario(path)
        mark = "*" if name == DEFAULT_SCENARIO else " "
        print(
            f"{mark} {name:<26} {scenario.domain:<12} {scenario.task.tool:<9} "
            f"{len(scenario.objects)}"
        )
    print("* the default scenario")
    return 0


def snapshot_command(args: argparse.Namespace) -> int:
    """Save the camera's RGB and depth views (and with --overview a wide view) as a PNG."""
    from toolsmith.worlds.files import check_output_file
    from toolsmith.worlds.snapshot import save_snapshot
    from toolsmith.worlds.world import World

    out = Path(args.out)
    check_output_file(out, "--out")
    if not out.parent.is_dir():
        raise ScenarioError(f"--out: {out.parent}: no such folder")
    if out.suffix.lower() != ".png":
        raise ScenarioError(f"--out: expected a .png file, got {out.name!r}")
    with World.create(args.scenario) as world:
        save_snapshot(world, out, overview=args.overview)
    views = "RGB, depth and overview" if args.overview else "RGB and depth"
    print(f"wrote {out} ({views} of {args.scenario})")
    return 0


def try_command(args: argparse.Namespace) -> int:
    """Join the two objects into a tool and use it on the scenario's task.

    Returns:
        0 when the tool worked, 1 when the join or the use failed.

    Raises:
        ScenarioError: on an unknown scenario or object (the valid names are listed).
    """
    from toolsmith.manipulation.skills.context import SkillContext
    from toolsmith.manipulation.skills.join import JoinSkill
    from toolsmith.manipulation.skills.results import run_skill
    from toolsmith.manipulation.skills.use import UseSkill
    from toolsmith.worlds.scenario import load_scenario
    from toolsmith.worlds.world import World

    scenario = load_scenario(args.scenario)
    _check_objects(scenario, args.action_part, args.handle)
    task = _use_action(scenario, args.use)
    with World.create(scenario, gui=args.gui, seed=args.seed) as world:
        ctx = SkillContext.from_world(world)
        use = UseSkill(ctx, None, task)
        join = JoinSkill(ctx, args.action_part, args.handle)
        joined = run_skill(join, on_step=_real_time() if args.gui else None)
        print(_join_line(joined, args.handle, _kind(ctx.spec(args.handle))))
        results = [joined]
        if joined.success:
            used = run_skill(use, on_step=_real_time() if args.gui else None)
            print(f"use {task}: {used.reason}")
            results.append(used)
        print(_timing(results))
    return 0 if all(r.success for r in results) and len(results) == 2 else 1


def _use_action(scenario: Scenario, use: str | None) -> str:
    """Return the tool-use action to run: ``--use``, else the task's only one."""
    uses = scenario.task.uses
    if use is None:
        if len(uses) > 1:
            raise ScenarioError(
                f"--use: the {scenario.task.tool} task of {scenario.name} allows "
                f"{' or '.join(uses)}; say which tool to build"
            )
        return uses[0]
    if use not in uses:
        raise ScenarioError(f"--use: expected one of {', '.join(uses)}, got {use!r}")
    return use


def _check_objects(scenario: Scenario, action_part: str, handle: str) -> None:
    """Raise unless both names are objects of the scenario and differ."""
    names = scenario.object_names
    for role, name in (("ACTION_PART", action_part), ("HANDLE", handle)):
        if name not in names:
            raise ScenarioError(
                f"{role}: {name!r} is not an object of {scenario.name} "
                f"(objects: {', '.join(names)})"
            )
    if action_part == handle:
        raise ScenarioError(f"ACTION_PART and HANDLE are both {handle!r}; give two objects")


def _kind(handle: ObjectSpec) -> str:
    from toolsmith.manipulation.skills.attachments import join_kind

    return join_kind(handle)


def _join_line(result: SkillResult, handle: str, kind: str) -> str:
    """``join: ok (magnetic, strength 40 N): ...`` or ``join: failed (grasp): ...``."""
    if result.success:
        strength = result.measured.get("strength_n", 0.0)
        return f"join: ok ({kind}, strength {strength:.3g} N): {result.reason}"
    return f"join: failed ({kind} with {handle}): {result.reason}"


def _timing(results: list[SkillResult]) -> str:
    """One line with the simulated and wall-clock time of the skills."""
    sim = sum(r.sim_time_s for r in results)
    wall = sum(r.duration_s for r in results)
    factor = sim / wall if wall > 0 else 0.0
    return f"time: {sim:.1f} s simulated in {wall:.1f} s ({factor:.1f}x real time)"


def _real_time() -> Callable[[float], None]:
    """A step callback that slows the simulation to real time (for watching in the GUI)."""
    start = time.perf_counter()

    def pace(sim_time_s: float) -> None:
        ahead = sim_time_s - (time.perf_counter() - start)
        if ahead > 0.0:
            time.sleep(ahead)

    return pace
