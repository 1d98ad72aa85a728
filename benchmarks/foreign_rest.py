"""Find the resting rotation of every declared foreign object by dropping it (maintenance).

Run from the repository root with the project's virtual environment::

    .venv/bin/python -m benchmarks.foreign_rest [--rounds 6] [--write]

Each round drops every object of ``worlds/data/foreign/objects.json`` onto a plane in a DIRECT
world, in its declared resting frame (``rest_quaternion``, identity when absent) at a yaw that
changes every round, lets it settle for 3 s and takes the rotation it came to rest in. An object
that moved more than 1 cm or turned (|q . q0| <= 0.9995) gets that rotation composed into its
``rest_quaternion``, and the next round drops it in that frame; the rounds stop when every object
stays where it was dropped. ``--write`` writes the file back after each round (one object per
line); without it the rounds run on a scratch copy and the changes are only printed. This is
how the shipped ``rest_quaternion`` values were found (6 rounds, every object at rest after 5).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p

from benchmarks.outputs import check_out
from toolsmith.worlds import foreign
from toolsmith.worlds.bodies import resting_pose, spawn_object
from toolsmith.worlds.files import write_atomic
from toolsmith.worlds.object_spec import ObjectSpec

SETTLE_STEPS = 720
"""3 s at 240 Hz."""


def settle(specs: Mapping[str, ObjectSpec], round_index: int) -> dict[str, tuple[Any, bool]]:
    """Drop every object; return name -> (its resting rotation, whether it stayed put)."""
    client = p.connect(p.DIRECT)
    try:
        p.setGravity(0, 0, -9.81, physicsClientId=client)
        plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client)
        p.createMultiBody(0, plane, physicsClientId=client)
        started = {}
        for i, (name, spec) in enumerate(specs.items()):
            pose = resting_pose(
                spec, 0.5 * (i % 9), 0.5 * (i // 9), 0.01, 0.3 * i + 0.7 * round_index
            )
            started[name] = (spawn_object(client, spec, pose), pose)
        for _ in range(SETTLE_STEPS):
            p.stepSimulation(physicsClientId=client)
        out = {}
        for name, (body, pose) in started.items():
            position, rotation = p.getBasePositionAndOrientation(body, physicsClientId=client)
            drift = float(np.hypot(position[0] - pose.position[0], position[1] - pose.position[1]))
            tilt = abs(float(np.dot(rotation, pose.quaternion)))
            out[name] = (rotation, drift < 0.01 and tilt > 0.9995)
        return out
    finally:
        p.disconnect(client)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the rounds; print (and with ``--write`` store) the changed rotations."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=6, help="drop rounds at most")
    parser.add_argument("--write", action="store_true", help="write the file back")
    args = parser.parse_args(argv)
    if args.write:
        check_out(parser, foreign.FOREIGN_FILE, "--write")
    document = json.loads(foreign.FOREIGN_FILE.read_text(encoding="utf-8"))
    with tempfile.TemporaryDirectory() as scratch:
        # Each round drops the rotations found so far: the declarations as they stand in
        # ``document``, written where load_foreign reads them (the file itself only with --write).
        draft = Path(scratch) / foreign.FOREIGN_FILE.name
        for round_index in range(args.rounds):
            draft.write_text(json.dumps(document), encoding="utf-8")
            if not _round(document, draft, round_index, args.write):
                break
    return 0


def _round(document: dict[str, Any], draft: Path, round_index: int, write: bool) -> bool:
    """Drop the objects declared in ``draft``; compose the rotations of those that moved.

    Returns:
        Whether some object moved (another round is needed).
    """
    foreign.load_foreign.cache_clear()
    outcome = settle(foreign.load_foreign(draft), round_index)
    moved = [name for name, (_, still) in outcome.items() if not still]
    print(f"round {round_index}: {len(moved)} not at rest {moved}")
    if not moved:
        return False
    for entry in document["objects"]:
        if entry["name"] in moved:
            before = entry.get("rest_quaternion", [0.0, 0.0, 0.0, 1.0])
            _, turned = p.multiplyTransforms(
                [0, 0, 0], outcome[entry["name"]][0], [0, 0, 0], before
            )
            entry["rest_quaternion"] = [round(v, 6) for v in turned]
    if write:
        lines = ",\n".join("    " + json.dumps(entry) for entry in document["objects"])
        write_atomic(foreign.FOREIGN_FILE, '{\n  "objects": [\n' + lines + "\n  ]\n}\n")
    return True


if __name__ == "__main__":
    sys.exit(main())
