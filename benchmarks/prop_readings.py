"""How far the camera's readings of the props' moving parts are from the truth.

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.prop_readings [--cases 20] [--seed 0] [--out FILE.json]

For each prop whose moving part the skills aim at (the nail head, the screw slot, the egg), the
built-in scenario's world is built once; then, case by case, the part is set to a seeded random
state (the nail driven 0 to its full protrusion, the screw turned anywhere, the egg moved up to
5 cm from the pan's middle and let settle, and, as ``pan_wall``, against the pan's wall on any
side), a frame of the fixed camera (with its depth noise) is taken and read
(:func:`toolsmith.perception.prop_readings.read_prop`), and the reading is compared with the
simulator's truth: the nail head's height error (mm), the slot's yaw error (degrees, modulo half
a turn), the egg centre's horizontal error (mm). Median and max per prop, plus the unread cases.
Beside each, the baseline of not reading: the error of aiming at the state the robot is told
(the nail at its starting protrusion, the slot at the screw's told turn, the egg at the pan's
middle). Writes ``benchmarks/results/prop_readings.json``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.outputs import check_out, write_json

SCENARIOS = {
    "nail": "woodworking-hit-nail",
    "screw": "woodworking-screw-slot",
    "pan": "cooking-flip-eggs",
    "pan_wall": "cooking-flip-eggs",
}
"""The built-in scenario each prop is measured in."""

EGG_OFFSET_M = 0.05
"""The egg is moved up to this far from the pan's middle (m)."""


def _nail_case(world: Any, rng: np.random.Generator) -> tuple[float, float]:
    """Drive the nail a random depth; return the read and the told head height's errors, mm."""
    import pybullet as p

    from toolsmith.perception.prop_readings import read_prop
    from toolsmith.worlds.props.registry import told_params

    nail = world.props[0]
    depth = float(rng.uniform(0.0, nail.params.protrusion_m))
    p.resetJointState(nail.body_id, 0, depth, physicsClientId=world.client_id)
    reading = read_prop(world.camera.capture(), told_params(nail))
    told = 1000.0 * depth  # the head where it started
    if reading.target_m is None:
        return math.nan, told
    return 1000.0 * abs(float(reading.target_m[2]) - nail.target_position()[2]), told


def _screw_case(world: Any, rng: np.random.Generator) -> tuple[float, float]:
    """Turn the screw to a random angle; return the read and the told slot yaw's errors, deg."""
    import pybullet as p

    from toolsmith.perception.prop_readings import read_prop, yaw_of
    from toolsmith.worlds.props.registry import told_params

    screw = world.props[0]
    angle = float(rng.uniform(-math.pi, math.pi))
    p.resetJointState(screw.body_id, 0, angle, physicsClientId=world.client_id)
    reading = read_prop(world.camera.capture(), told_params(screw))
    told = _half_turn_deg(yaw_of(screw.pose) - screw.slot_yaw())
    if reading.slot_yaw_rad is None:
        return math.nan, told
    return _half_turn_deg(reading.slot_yaw_rad - screw.slot_yaw()), told


def _half_turn_deg(angle_rad: float) -> float:
    """The size of ``angle_rad`` as a direction without a sense, degrees in [0, 90]."""
    return abs((math.degrees(angle_rad) + 90.0) % 180.0 - 90.0)


def _pan_case(world: Any, rng: np.random.Generator) -> tuple[float, float]:
    """Move the egg to a random spot and let it settle; return the read and told errors, mm."""
    radius = EGG_OFFSET_M * math.sqrt(float(rng.uniform()))
    return _egg_at(world, radius, float(rng.uniform(0.0, 2.0 * math.pi)))


def _pan_wall_case(world: Any, rng: np.random.Generator) -> tuple[float, float]:
    """Move the egg against the pan's wall (where a failed flip may leave it), any side."""
    prm = world.props[0].params
    radius = prm.pan_radius_m - prm.wall_thickness_m - prm.pancake_radius_m - 0.001
    return _egg_at(world, radius, float(rng.uniform(0.0, 2.0 * math.pi)))


def _egg_at(world: Any, radius: float, angle: float) -> tuple[float, float]:
    """Put the egg ``radius`` (m) from the pan's middle toward ``angle``; read it; errors, mm."""
    import pybullet as p

    from toolsmith.perception.prop_readings import read_prop
    from toolsmith.worlds.props.registry import told_params

    pan, cid = world.props[0], world.client_id
    x, y, z = pan.pose.position
    rest = z + pan.params.base_thickness_m + pan.params.pancake_thickness_m / 2 + 0.002
    spot = [x + radius * math.cos(angle), y + radius * math.sin(angle), rest]
    p.resetBasePositionAndOrientation(pan.pancake_id, spot, [0, 0, 0, 1], physicsClientId=cid)
    for _ in range(60):
        p.stepSimulation(physicsClientId=cid)
    reading = read_prop(world.camera.capture(), told_params(pan))
    truth = np.asarray(pan.target_position())
    told = 1000.0 * float(np.linalg.norm(np.asarray(pan.pose.position[:2]) - truth[:2]))
    if reading.target_m is None:
        return math.nan, told
    return 1000.0 * float(np.linalg.norm(reading.target_m[:2] - truth[:2])), told


CASES: dict[str, tuple[str, Callable[[Any, np.random.Generator], tuple[float, float]]]] = {
    "nail": ("nail_z_error_mm", _nail_case),
    "screw": ("screw_yaw_error_deg", _screw_case),
    "pan": ("pancake_error_mm", _pan_case),
    "pan_wall": ("pancake_error_mm", _pan_wall_case),
}
"""Prop kind -> (the error's name, one seeded case: the reading's and the told state's error)."""


def _measure(kind: str, cases: int, seed: int) -> dict[str, Any]:
    """Run ``cases`` seeded cases of one prop; return the error's summary and values."""
    from toolsmith.worlds.world import World

    name, case = CASES[kind]
    rng = np.random.default_rng([seed, len(kind)])
    with World.create(SCENARIOS[kind], seed=seed) as world:
        pairs = [case(world, rng) for _ in range(cases)]
    read = [e for e, _ in pairs if not math.isnan(e)]
    told = [t for _, t in pairs]
    return {
        "error": name,
        "cases": cases,
        "unread": cases - len(read),
        "median": round(statistics.median(read), 3) if read else None,
        "max": round(max(read), 3) if read else None,
        "values": [round(e, 3) for e in read],
        "told_median": round(statistics.median(told), 3),
        "told_max": round(max(told), 3),
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Measure every prop's readings, print the summary, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=20, help="cases per prop (default: 20)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the cases (default: 0)")
    default = Path("benchmarks/results/prop_readings.json")
    parser.add_argument("--out", type=Path, default=default, help=f"JSON file (default: {default})")
    args = parser.parse_args(argv)
    if args.cases < 1:
        parser.error(f"--cases: expected at least 1, got {args.cases}")
    check_out(parser, args.out)
    started = time.perf_counter()
    results = {kind: _measure(kind, args.cases, args.seed) for kind in CASES}
    for kind, r in results.items():
        print(f"{kind}: {r['error']} median {r['median']}, max {r['max']} "
              f"({r['unread']} of {r['cases']} unread); the told state: median "
              f"{r['told_median']}, max {r['told_max']}")  # fmt: skip
    write_json(args.out, {"command": "python -m benchmarks.prop_readings", "cases": args.cases,
                          "seed": args.seed, "seconds": round(time.perf_counter() - started, 1),
                          "props": results})  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
