"""Scenario suites: seeded scenes drawn, not chosen, written as scenario JSON.

A suite scene is one tool's task (its props from the tool's built-in scenario, each drawn within
:data:`PROP_DRAW_M` of its built-in place) with ten objects: :data:`FOREIGN_PER_SCENE` of them
drawn uniformly from the test-only foreign objects (:mod:`worlds.foreign`: YCB scans and meshes
from the pybullet wheel), the rest uniformly from the catalogue's 58 objects. Every object's
position is drawn uniformly over the reachable table top and its yaw uniformly over a full turn,
clear of everything already placed (:data:`PROP_CLEARANCE_M` from the props). Nothing about the
scene is chosen to make some construction work or fail: the executive's ``suite build`` finds
its truth by physics, every ordered pair the static rules allow (:func:`attachable_pairs`) joined
and used in :data:`COPIES` perturbed copies (:func:`perturbed_copy`). Generation is a pure
function of (seed, tool, scene index, attempt).

An adaptability suite (``adapt-sim``) has scenes of the three adaptability tasks
(:data:`worlds.scenario.ADAPT_TASKS`: fasten, cook, clean), each with the props of both its tools
(:data:`ADAPT_PROPS`); its pairs are tried as either tool.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import pybullet as p

from toolsmith.worlds.catalogue import Catalogue, load_catalogue
from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.foreign import held_out_names, missing_families
from toolsmith.worlds.layout import TABLE_TOP_Z_M, is_on_table, is_reachable, table_top_bounds_m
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

OBJECT_MARGIN_M = 0.03
"""Objects are drawn at least this far inside the table's edges (m)."""

OBJECT_MIN_X_M = 0.22
"""Objects are drawn at least this far in front of the robot's base (m): nearer, the hand
cannot come down on them from above."""

PROP_CLEARANCE_M = 0.04
"""Objects are drawn at least this far from the props (m), so that a prop stays usable."""

PROP_DRAW_M: tuple[float, float] = (0.06, 0.04)
"""Each prop is drawn uniformly within this many metres (x, y) of its built-in place."""

FOREIGN_PER_SCENE = 3
"""Objects of each scene drawn from the test-only foreign objects (the rest: the catalogue)."""

COPIES = 3
"""Perturbed copies of a scene its truth is decided over, and runs a benchmark repeats."""

COPY_JITTER_M = 0.01
"""A copy moves every object by up to this much in x and y (m, uniform)."""

COPY_JITTER_DEG = 10.0
"""A copy turns every object by up to this much about z (degrees, uniform)."""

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
            "cook": (("pan", 0.5, -0.32, {}), ("pot", 0.33, 0.32, {})),
            "clean": (("rake_zone", 0.58, -0.26, {}), ("pane", 0.3, -0.29, {})),
        }
    )
)
"""Each adaptability task's two props: kind, x, y (m) and parameters, each drawn within
:data:`PROP_DRAW_M` of its place here. Cook's pan stands at the flip scenario's place and its pot
at the scoop scenario's place mirrored across the table (y -> -y): a spatula's flip is reached
far less often on the +y side than a ladle's scoop (docs/measurements.md, "Cook's props"). The
first cook placement (pan at x = 0.64 m, pot at 0.24 m) had no draw accepted in 58."""


@dataclass(frozen=True)
class SuiteSpec:
    """A suite: its tools, scenes per tool and objects per scene.

    Attributes:
        name: The suite's name, e.g. ``paper-sim``.
        tools: The tools it has scenes for (keys of :data:`TOOL_SCENARIOS`).
        per_tool: Scenes per tool.
        objects: Objects per scene.
        foreign: How many of them are drawn from the test-only foreign objects.
        adapt: Whether ``tools`` are adaptability tasks (fasten, cook, clean), each scene
            allowing either of two tools.
    """

    name: str
    tools: tuple[str, ...]
    per_tool: int
    objects: int = 10
    foreign: int = FOREIGN_PER_SCENE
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
        if self.per_tool < 1 or self.objects < 2 or not 0 <= self.foreign <= self.objects:
            raise ScenarioError(f"suite {self.name!r}: expected per_tool >= 1, objects >= 2 "
                                "and 0 <= foreign <= objects")  # fmt: skip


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


def _task_base(suite: SuiteSpec, tool: str) -> tuple[str, ScenarioTask, tuple[PropSpec, ...]]:
    """Return the domain, task and built-in props of one of the suite's tools (or tasks)."""
    if not suite.adapt:
        base = load_scenario(TOOL_SCENARIOS[tool])
        return base.domain, base.task, base.props
    props = tuple(
        PropSpec(kind, Pose.from_xyz_yaw(x, y, TABLE_TOP_Z_M, 0.0), MappingProxyType(dict(prm)))
        for kind, x, y, prm in ADAPT_PROPS[tool]
    )
    domain = load_scenario(TOOL_SCENARIOS[adapt_uses(tool)[0]]).domain
    return domain, ScenarioTask(tool, ADAPT_DESCRIPTIONS[tool]), props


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
) -> Scenario:
    """Draw one scene: the tool's props, then ten objects placed uniformly, without overlap.

    Args:
        suite: The suite.
        tool: One of ``suite.tools`` (an adaptability task for an adapt suite).
        index: The scene's index within the tool, from 0.
        seed: The suite seed.
        attempt: The redraw number; each gives a different, reproducible scene.
        catalogue: The object catalogue (foreign objects included); default the built-in one.

    Returns:
        The scene, without ``truth`` (physics decides it), with a seed of its own.

    Raises:
        ScenarioError: An unknown tool, too few foreign objects, or no placement found after
            many draws.
    """
    if tool not in suite.tools:
        raise ScenarioError(f"unknown tool {tool!r} for suite {suite.name!r} "
                            f"(valid: {', '.join(suite.tools)})")  # fmt: skip
    catalogue = catalogue or load_catalogue()
    domain, task, built_in = _task_base(suite, tool)
    rng = np.random.default_rng([seed, suite.tools.index(tool), index, attempt])
    name = scene_name(suite.name, tool, index)
    for _ in range(20):
        # The scene's seed places the props' own items (rake blocks, beans, dirt): objects are
        # kept clear of them where the scene will have them.
        scene_seed = int(rng.integers(0, 2**31 - 1))
        props = tuple(_drawn_prop(prop, rng) for prop in built_in)
        names = draw_objects(suite, catalogue, rng)
        placed = _place(props, names, rng, name, scene_seed)
        if placed is not None:
            return Scenario(name, domain, task, tuple(placed), props, scene_seed)
    raise ScenarioError(f"{name}: found no placement")


def draw_objects(suite: SuiteSpec, catalogue: Catalogue, rng: np.random.Generator) -> list[str]:
    """Draw a scene's object names: ``suite.foreign`` test-only foreign ones, the rest core.

    Raises:
        ScenarioError: When the catalogue has too few of either (the foreign meshes absent).
    """
    absent = missing_families()
    if absent:
        raise ScenarioError(f"suite {suite.name!r}: the foreign objects of {', '.join(absent)} "
                            "are absent (is ../shared/data beside the project?); a suite drawn "
                            "without them would be another suite")  # fmt: skip
    foreign = held_out_names({n: s for n, s in catalogue.items() if s.family != "catalogue"})
    core = catalogue.core().names()
    if len(foreign) < suite.foreign or len(core) < suite.objects - suite.foreign:
        raise ScenarioError(f"suite {suite.name!r}: needs {suite.foreign} test-only foreign "
                            f"objects, the catalogue has {len(foreign)} (is ../shared/data "
                            "beside the project?)")  # fmt: skip
    drawn = [foreign[int(i)] for i in rng.choice(len(foreign), suite.foreign, replace=False)]
    rest = suite.objects - suite.foreign
    drawn += [core[int(i)] for i in rng.choice(len(core), rest, replace=False)]
    return [drawn[int(i)] for i in rng.permutation(len(drawn))]


def _drawn_prop(prop: PropSpec, rng: np.random.Generator) -> PropSpec:
    """Return ``prop`` moved uniformly within :data:`PROP_DRAW_M` of its built-in place."""
    x, y, z = prop.pose.position
    dx, dy = (float(rng.uniform(-d, d)) for d in PROP_DRAW_M)
    return PropSpec(prop.kind, Pose((x + dx, y + dy, z), prop.pose.quaternion), prop.parameters)


def _place(
    props: Sequence[PropSpec],
    names: Sequence[str],
    rng: np.random.Generator,
    where: str,
    seed: int,
) -> list[PlacedObject] | None:
    """Place each object uniformly, clear of everything spawned before it.

    Args:
        props: The scene's props.
        names: The objects, in placing order.
        rng: The draw's generator.
        where: How messages name the scene.
        seed: The scene's seed, which places the props' own items.

    Returns:
        The placed objects, or None when the props overlap or some object found no free spot.
    """
    from toolsmith.worlds.world import table_with_props

    try:
        with table_with_props(props, seed, where) as (client_id, (plane, table, _), built):
            spawn = catalogue_spawner()
            prop_ids = tuple(int(b) for prop in built for b in prop.body_ids)
            placed = []
            for name in names:
                spot = _free_spot(client_id, spawn, name, rng, (plane, table), prop_ids)
                if spot is None:
                    return None
                placed.append(spot)
            return placed
    except ScenarioError:  # the drawn props overlap: redraw
        return None


def _free_spot(
    client_id: int,
    spawn: ObjectSpawner,
    name: str,
    rng: np.random.Generator,
    floor: tuple[int, int],
    props: tuple[int, ...],
    tries: int = 80,
) -> PlacedObject | None:
    """Spawn ``name`` at uniform spots and yaws until one is clear of every body but ``floor``.

    A spot is on the table (:data:`OBJECT_MARGIN_M` inside), within reach, at least
    :data:`OBJECT_MIN_X_M` in front of the robot and :data:`PROP_CLEARANCE_M` from the props.
    """
    x_min, x_max, y_min, y_max = table_top_bounds_m()
    count = p.getNumBodies(physicsClientId=client_id)
    bodies = [p.getBodyUniqueId(i, physicsClientId=client_id) for i in range(count)]
    others = [b for b in bodies if b not in floor]
    for _ in range(tries):
        x, y = float(rng.uniform(x_min, x_max)), float(rng.uniform(y_min, y_max))
        yaw = float(rng.uniform(0.0, 2.0 * math.pi))
        if not (is_on_table(x, y, OBJECT_MARGIN_M) and is_reachable(x, y) and x >= OBJECT_MIN_X_M):
            continue
        pose = Pose.from_xyz_yaw(x, y, TABLE_TOP_Z_M, yaw)
        body = int(spawn(client_id, name, pose))
        rest_on_table(client_id, body)
        if all(_clear(client_id, body, other) for other in others) and not any(
            p.getClosestPoints(body, prop, PROP_CLEARANCE_M, physicsClientId=client_id)
            for prop in props
        ):
            return PlacedObject(name, pose)
        p.removeBody(body, physicsClientId=client_id)
    return None


def perturbed_copy(scene: Scenario, copy: int, tries: int = 20) -> Scenario:
    """Return copy ``copy`` of a scene: every object jittered, another world seed.

    Each object moves by a uniform draw in [-:data:`COPY_JITTER_M`, +:data:`COPY_JITTER_M`] along
    x and along y (so up to 1.4 cm in all) and turns by up to :data:`COPY_JITTER_DEG`; the props
    stay. A draw that makes two bodies overlap is drawn
    again. The copy is a pure function of the scene and ``copy``.

    Raises:
        ScenarioError: When no draw in ``tries`` is clear.
    """
    from toolsmith.worlds.world import World

    rng = np.random.default_rng([scene.seed, 7919, copy])
    for _ in range(tries):
        moved = []
        for placed in scene.objects:
            x, y, z = placed.pose.position
            dx, dy = rng.uniform(-COPY_JITTER_M, COPY_JITTER_M, size=2)
            turn = math.radians(float(rng.uniform(-COPY_JITTER_DEG, COPY_JITTER_DEG)))
            pose = Pose.from_xyz_yaw(x + dx, y + dy, z, _yaw(placed.pose) + turn)
            moved.append(PlacedObject(placed.name, pose, placed.on_table))
        candidate = dataclasses.replace(scene, name=f"{scene.name}-copy{copy}",
                                        objects=tuple(moved),
                                        seed=int(rng.integers(0, 2**31 - 1)))  # fmt: skip
        try:
            with World.create(candidate):
                return candidate
        except ScenarioError:
            continue
    raise ScenarioError(f"{scene.name}: no clear copy {copy} in {tries} draws")


def _yaw(pose: Pose) -> float:
    """Return the yaw (rad) of an upright pose."""
    qx, qy, qz, qw = pose.quaternion
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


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
    x, y, _ = pose.position
    return {"x": round(x, 4), "y": round(y, 4), "yaw_deg": round(math.degrees(_yaw(pose)), 2)}


def _thaw(value: object) -> object:
    """Return a frozen JSON value as plain dicts and lists."""
    if isinstance(value, Mapping):
        return {str(k): _thaw(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [_thaw(v) for v in value]
    return value
