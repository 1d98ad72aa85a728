"""Scenario suites: seeded scenes of candidate objects for each tool, written as scenario JSON.

A suite scene is one tool's task (its props from the tool's built-in scenario) with ten
candidate objects from the catalogue, placed on the table without overlap, and a designated
construction (action part, handle) meant to be the only one that works. Physics decides whether
it is: the executive's ``suite build`` joins and uses every ordered pair that can attach at all
(:func:`attachable_pairs`, the paper's static rules) and keeps a scene only when the designated
pair alone succeeds. Generation is a pure function of (seed, tool, scene index, attempt).

An adaptability suite (``adapt-sim``) has scenes of the three adaptability tasks
(:data:`worlds.scenario.ADAPT_TASKS`: fasten, cook, clean), each with the props of both its tools
(:data:`ADAPT_PROPS`); the designated pair is the built-in scenario's of the tool in
:data:`ADAPT_DESIGNATED`, and verification keeps a scene only when no pair works as the other
tool either.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import pybullet as p

from toolsmith.worlds.catalogue import Catalogue, load_catalogue
from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.layout import TABLE_TOP_Z_M, is_on_table, is_reachable
from toolsmith.worlds.object_spec import ObjectSpec
from toolsmith.worlds.placement import (
    MIN_CLEARANCE_M,
    ObjectSpawner,
    catalogue_spawner,
    rest_on_table,
)
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.scenario import (
    ADAPT_USES,
    Construction,
    PlacedObject,
    PropSpec,
    Scenario,
    ScenarioTask,
    load_scenario,
)

TOOL_SCENARIOS: Mapping[str, str] = MappingProxyType(
    {
        "hit": "woodworking-hit-nail",
        "screw": "woodworking-screw-slot",
        "flip": "cooking-flip-eggs",
        "scoop": "cooking-scoop-soup",
        "rake": "cleaning-rake-blocks",
        "squeegee": "cleaning-squeegee-pane",
    }
)
"""Each tool -> the built-in scenario whose task, props and truth its suite scenes reuse."""

OBJECT_AREA_M: tuple[float, float, float, float] = (0.28, 0.72, -0.12, 0.5)
"""Where candidate objects are drawn: ``(x_min, x_max, y_min, y_max)`` in m, clear of the
props on the -y side and within the arm's comfortable reach, as in the built-in scenarios."""

ADAPT_DESCRIPTIONS: Mapping[str, str] = MappingProxyType(
    {
        "fasten": "Fasten the block: drive the nail 5 mm or turn the screw 90 degrees, with a "
        "hammer or a screwdriver built from two of the objects.",
        "cook": "Ready the meal: flip the egg in the pan or carry 3 beans from the pot to the "
        "bowl, with a spatula or a ladle built from two of the objects.",
        "clean": "Tidy up: rake 3 blocks into the zone or wipe the pane, with a rake or a "
        "squeegee built from two of the objects.",
    }
)
"""Each adaptability task's description."""

ADAPT_PROPS: Mapping[str, tuple[tuple[str, float, float, Mapping[str, float]], ...]] = (
    MappingProxyType(
        {
            "fasten": (("nail", 0.36, -0.3, {}), ("screw", 0.64, -0.3, {})),
            "cook": (("pan", 0.64, -0.3, {}), ("pot", 0.24, -0.34, {"bowl_offset_x_m": 0.2})),
            "clean": (("rake_zone", 0.58, -0.26, {}), ("pane", 0.3, -0.29, {})),
        }
    )
)
"""Each adaptability task's two props: kind, x, y (m) and parameters. Placed so that each tool's
built-in pair does its use with the other prop on the table (checked by the suite tests)."""

PAIR_KEEP_OUT_M: Mapping[str, float] = MappingProxyType(
    {"rake": 0.06, "squeegee": 0.06, "fasten": 0.06, "cook": 0.06, "clean": 0.06}
)
"""Per tool (or adaptability task): distractors are kept at least this far from the designated
pair (m), clear of the hand's approach. Drawn with none, 15 of 20 draws of the first rake scene
failed their own designated pair (the hand could not descend onto the tongs past a neighbour);
the hit, screw, flip and scoop scenes of paper-sim were drawn with none and keep it, so that the
suite rebuilds as it was written."""

EXCLUDE_RIVALS = frozenset({"rake", "squeegee", "clean"})
"""Tools whose redraws leave out the distractors of the rival constructions that rejected the
scene's earlier draws. Raking and wiping hold in physics with many parts in the tongs or on a
screwdriver (a card, a wooden square, most foams): drawn afresh, 8 of the first 8 rake draws and
5 of the first 6 squeegee draws had a second working construction, as did the first 5 draws
of the first clean (rake or squeegee) scene. The other tools' and tasks' scenes were
accepted without this and keep being drawn without it, so that the suite rebuilds as written."""

PAIR_JITTER_M = 0.02
"""Seeded jitter of the designated pair around its built-in scenario's poses (m)."""


@dataclass(frozen=True)
class SuiteSpec:
    """A suite: its tools, scenes per tool and objects per scene.

    Attributes:
        name: The suite's name, e.g. ``paper-sim``.
        tools: The tools it has scenes for (keys of :data:`TOOL_SCENARIOS`).
        per_tool: Scenes per tool.
        objects: Candidate objects per scene (the designated pair included).
        max_magnetic_distractors: At most this many distractors carry magnets; magnet pairs
            are the easiest accidental second construction.
        adapt: Whether ``tools`` are adaptability tasks (fasten, cook, clean), each scene
            allowing either of two tools by its domain and only one by its objects.
    """

    name: str
    tools: tuple[str, ...]
    per_tool: int
    objects: int = 10
    max_magnetic_distractors: int = 2
    adapt: bool = False

    def __post_init__(self) -> None:
        """Check tools, counts.

        Raises:
            ScenarioError: Naming the field.
        """
        valid = tuple(ADAPT_PROPS) if self.adapt else tuple(TOOL_SCENARIOS)
        unknown = [t for t in self.tools if t not in valid]
        if unknown:
            raise ScenarioError(
                f"suite {self.name!r}: tools: unknown {', '.join(unknown)} "
                f"(valid: {', '.join(valid)})"
            )
        if self.per_tool < 1 or self.objects < 2:
            raise ScenarioError(f"suite {self.name!r}: expected per_tool >= 1 and objects >= 2")


SUITES: Mapping[str, SuiteSpec] = MappingProxyType(
    {
        "paper-sim": SuiteSpec("paper-sim", tuple(TOOL_SCENARIOS), per_tool=10),
        "adapt-sim": SuiteSpec("adapt-sim", tuple(ADAPT_PROPS), per_tool=10, adapt=True),
    }
)
"""The suites ``toolsmith suite build`` knows."""


def get_suite(name: str) -> SuiteSpec:
    """Return the suite called ``name``.

    Raises:
        ScenarioError: Unknown name (the valid ones are listed).
    """
    if name not in SUITES:
        raise ScenarioError(f"unknown suite {name!r} (valid: {', '.join(SUITES)})")
    return SUITES[name]


def can_attach(part: ObjectSpec, handle: ObjectSpec) -> bool:
    """Return whether the paper's static rules allow ``handle`` to attach ``part`` at all.

    A screwdriver handle pierces a pierceable part, pliers or tongs grasp any part, and
    anything else joins by magnets, which both need. Whether it holds is physics' call.
    """
    if part.name == handle.name:
        return False
    if handle.piercing_tool:
        return part.pierceable
    if handle.grasp_tool is not None:
        return True
    return bool(part.magnets) and bool(handle.magnets)


def attachable_pairs(names: Sequence[str], catalogue: Catalogue) -> list[Construction]:
    """Return every ordered (action part, handle) pair of ``names`` that :func:`can_attach`."""
    return [
        Construction(part, handle)
        for handle in names
        for part in names
        if can_attach(catalogue.spec(part), catalogue.spec(handle))
    ]


def adapt_uses(task: str) -> tuple[str, str]:
    """Return the two tool-use actions of adaptability task ``task``."""
    if task in ADAPT_USES:
        return ADAPT_USES[task]
    raise ScenarioError(f"unknown adaptability task {task!r} (valid: {', '.join(ADAPT_PROPS)})")


ADAPT_DESIGNATED: Mapping[str, str] = MappingProxyType(
    {"fasten": "screw", "cook": "scoop", "clean": "squeegee"}
)
"""The tool whose built-in pair each adaptability task's scenes designate. The other tool's
built-in pairs cannot be the one construction of a scene (``toolsmith try`` on the two-prop
layout): metal_square on wood_long_endPoint also turns the screw, plastic_claw in the tongs also
wipes the pane, and metal_square in the tongs did not flip the egg beside the pot."""


def designated_tool(suite: SuiteSpec, tool: str, index: int) -> str:
    """Return the tool whose built-in pair scene ``index`` of ``tool`` designates."""
    if not suite.adapt:
        return tool
    if ADAPT_DESIGNATED[tool] not in adapt_uses(tool):
        raise ScenarioError(f"{tool}: designated tool {ADAPT_DESIGNATED[tool]!r} is not its tool")
    return ADAPT_DESIGNATED[tool]


def _adapt_base(task: str, tool: str) -> Scenario:
    """Return ``tool``'s built-in scenario turned into adaptability task ``task`` (both props)."""
    base = load_scenario(TOOL_SCENARIOS[tool])
    props = tuple(
        PropSpec(kind, Pose.from_xyz_yaw(x, y, TABLE_TOP_Z_M, 0.0), MappingProxyType(dict(prm)))
        for kind, x, y, prm in ADAPT_PROPS[task]
    )
    assert base.truth is not None
    truth = Construction(base.truth.action_part, base.truth.handle, tool)
    adapt_task = ScenarioTask(task, ADAPT_DESCRIPTIONS[task])
    return Scenario(f"{base.name}-{task}", base.domain, adapt_task, base.objects, props, base.seed,
                    truth=truth)  # fmt: skip


def scene_name(suite: str, tool: str, index: int) -> str:
    """Return the scenario name of a suite scene, e.g. ``paper-sim-hit-03``."""
    return f"{suite}-{tool}-{index:02d}"


def generate_scene(
    suite: SuiteSpec,
    tool: str,
    index: int,
    seed: int,
    attempt: int = 0,
    catalogue: Catalogue | None = None,
    exclude: frozenset[str] = frozenset(),
) -> Scenario:
    """Draw one scene: the tool's props, its designated pair and distractors, without overlap.

    Args:
        suite: The suite.
        tool: One of ``suite.tools`` (an adaptability task for an adapt suite).
        index: The scene's index within the tool, from 0.
        seed: The suite seed.
        attempt: The redraw number; each gives a different, reproducible scene.
        catalogue: The object catalogue; default the built-in one.
        exclude: Objects not to draw as distractors (the rivals of earlier draws).

    Returns:
        The scene, with ``truth`` the designated pair and a seed of its own.

    Raises:
        ScenarioError: An unknown tool, or no placement found after many draws.
    """
    if tool not in suite.tools:
        raise ScenarioError(f"unknown tool {tool!r} for suite {suite.name!r} "
                            f"(valid: {', '.join(suite.tools)})")  # fmt: skip
    catalogue = catalogue or load_catalogue()
    if suite.adapt:
        base = _adapt_base(tool, designated_tool(suite, tool, index))
    else:
        base = load_scenario(TOOL_SCENARIOS[tool])
    if base.truth is None:
        raise ScenarioError(f"{base.origin}: truth: needed as the designated pair")
    rng = np.random.default_rng([seed, suite.tools.index(tool), index, attempt])
    for _ in range(20):
        distractors = _draw_distractors(suite, base.truth, catalogue, rng, exclude)
        placed = _place(base, distractors, rng, PAIR_KEEP_OUT_M.get(tool, 0.0))
        if placed is not None:
            order = rng.permutation(len(placed))
            return Scenario(
                scene_name(suite.name, tool, index),
                base.domain,
                base.task,
                tuple(placed[i] for i in order),
                base.props,
                int(rng.integers(0, 2**31 - 1)),
                truth=base.truth,
            )
    raise ScenarioError(f"{scene_name(suite.name, tool, index)}: found no placement")


def _draw_distractors(
    suite: SuiteSpec,
    truth: Construction,
    catalogue: Catalogue,
    rng: np.random.Generator,
    exclude: frozenset[str] = frozenset(),
) -> list[str]:
    """Draw the distractor names from the core catalogue, capping the magnetic ones."""
    left_out = {truth.action_part, truth.handle, *exclude}
    pool = [n for n in catalogue.core().names() if n not in left_out]
    chosen: list[str] = []
    magnetic = 0
    for i in rng.permutation(len(pool)):
        name = pool[int(i)]
        has_magnets = bool(catalogue.spec(name).magnets)
        if has_magnets and magnetic >= suite.max_magnetic_distractors:
            continue
        magnetic += has_magnets
        chosen.append(name)
        if len(chosen) == suite.objects - 2:
            break
    return chosen


def _place(
    base: Scenario, distractors: Sequence[str], rng: np.random.Generator, keep_out_m: float = 0.0
) -> list[PlacedObject] | None:
    """Place the jittered designated pair, then each distractor clear of everything spawned.

    Distractors also keep at least ``keep_out_m`` from the pair.

    Returns:
        The placed objects (pair first), or None when some distractor found no free spot.
    """
    from toolsmith.worlds.world import World

    assert base.truth is not None
    pair_names = (base.truth.action_part, base.truth.handle)
    pair = tuple(_jitter(o, rng) for o in base.objects if o.name in pair_names)
    start = Scenario(f"{base.name}-pair", base.domain, base.task, pair, base.props, base.seed)
    try:
        world_context = World.create(start)
    except ScenarioError:  # the jittered pair overlaps a prop: redraw
        return None
    with world_context as world:
        spawn = catalogue_spawner()
        placed = list(pair)
        pair_ids = tuple(world.bodies[name] for name in pair_names)
        for name in distractors:
            floor = (world.plane_id, world.table_id)
            spot = _free_spot(world.client_id, spawn, name, rng, floor, pair_ids, keep_out_m)
            if spot is None:
                return None
            placed.append(spot)
    return placed


def _jitter(placed: PlacedObject, rng: np.random.Generator) -> PlacedObject:
    """Return ``placed`` moved by a seeded uniform jitter in x and y."""
    x, y, z = placed.pose.position
    dx, dy = rng.uniform(-PAIR_JITTER_M, PAIR_JITTER_M, size=2)
    return PlacedObject(placed.name, Pose((x + dx, y + dy, z), placed.pose.quaternion))


def _free_spot(
    client_id: int,
    spawn: ObjectSpawner,
    name: str,
    rng: np.random.Generator,
    floor: tuple[int, int],
    pair_ids: tuple[int, ...] = (),
    keep_out_m: float = 0.0,
    tries: int = 60,
) -> PlacedObject | None:
    """Spawn ``name`` at random spots until one is clear of every body but ``floor``.

    A spot must also be at least ``keep_out_m`` from each of the bodies ``pair_ids``.
    """
    x_min, x_max, y_min, y_max = OBJECT_AREA_M
    count = p.getNumBodies(physicsClientId=client_id)
    bodies = [p.getBodyUniqueId(i, physicsClientId=client_id) for i in range(count)]
    others = [b for b in bodies if b not in floor]
    for _ in range(tries):
        x, y = float(rng.uniform(x_min, x_max)), float(rng.uniform(y_min, y_max))
        yaw_deg = float(rng.choice(np.arange(0.0, 180.0, 15.0)))
        if not (is_on_table(x, y, 0.03) and is_reachable(x, y)):
            continue
        pose = Pose.from_xyz_yaw(x, y, TABLE_TOP_Z_M, math.radians(yaw_deg))
        body = int(spawn(client_id, name, pose))
        rest_on_table(client_id, body)
        if all(_clear(client_id, body, other) for other in others) and not any(
            p.getClosestPoints(body, pair, keep_out_m, physicsClientId=client_id)
            for pair in pair_ids
            if keep_out_m > 0.0
        ):
            return PlacedObject(name, pose)
        p.removeBody(body, physicsClientId=client_id)
    return None


def _clear(client_id: int, body: int, other: int) -> bool:
    """Return whether two bodies are at least :data:`MIN_CLEARANCE_M` apart (with a margin)."""
    margin = 2 * MIN_CLEARANCE_M
    return not p.getClosestPoints(body, other, margin, physicsClientId=client_id)


def scenario_json(scenario: Scenario) -> dict[str, object]:
    """Return a scenario as the JSON document :func:`worlds.scenario.load_scenario` reads.

    Objects resting on the table are written by x, y and yaw (deg); props by x, y, yaw and
    their parameters; the sensor ``faults`` only when there are some.
    """
    document: dict[str, object] = {
        "name": scenario.name,
        "domain": scenario.domain,
        "seed": scenario.seed,
        "task": {"tool": scenario.task.tool, "description": scenario.task.description},
        "objects": [{"name": o.name, **_planar(o.pose)} for o in scenario.objects],
        "props": [
            {"kind": s.kind, **_planar(s.pose), "parameters": _thaw(s.parameters)}
            for s in scenario.props
        ],
    }
    if scenario.truth is not None:
        truth = {"action_part": scenario.truth.action_part, "handle": scenario.truth.handle}
        if scenario.truth.tool is not None:
            truth["tool"] = scenario.truth.tool
        document["truth"] = truth
    if scenario.faults:
        document["faults"] = scenario.faults.to_json()
    return document


def _planar(pose: Pose) -> dict[str, float]:
    """Return x, y (m, rounded to 0.1 mm) and yaw (deg, 0.01) of an upright pose."""
    qx, qy, qz, qw = pose.quaternion
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    x, y, _ = pose.position
    return {"x": round(x, 4), "y": round(y, 4), "yaw_deg": round(math.degrees(yaw), 2)}


def _thaw(value: object) -> object:
    """Return a frozen JSON value as plain dicts and lists."""
    if isinstance(value, Mapping):
        return {str(k): _thaw(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [_thaw(v) for v in value]
    return value
