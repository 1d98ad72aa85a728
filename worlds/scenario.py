"""Scenarios: the task, the objects on the table, the props and the seed, read from JSON files.

This module is the only place that parses scenario files. A file looks like::

    {"name": "cooking-flip-eggs", "domain": "cooking", "seed": 7,
     "task": {"tool": "flip", "description": "Fry the egg: flip it over in the pan."},
     "objects": [{"name": "metal_square", "x": 0.4, "y": 0.25, "yaw_deg": 30}, ...],
     "props": [{"kind": "pan", "x": 0.45, "y": -0.3, "parameters": {"pan_radius_m": 0.12}}],
     "truth": {"action_part": "metal_square", "handle": "tongs"}}

A task's ``tool`` is one tool-use action of its domain, or one of the domain's adaptability
tasks (:data:`ADAPT_TASKS`: ``fasten``, ``cook``, ``clean``) that either of two tools achieves;
such a scenario has the props of both. ``faults`` (optional) makes the sensors lie, for the
failure-injection experiments: ``{"spectra": {"coin": "foam"}, "undeclared_magnets":
["wood_long_endPoint"]}`` reads coin's spectrum as foam's and declares no magnets on the stick.

Object names are catalogue names (``worlds/data/objects``); ``x``, ``y`` (m, world frame) and
``yaw_deg`` place them. Without ``z`` an object rests on the table: the world lowers it until its
lowest point touches the table top. With ``z`` (the object origin, its centre of mass, in m) and
optionally ``quaternion`` (x, y, z, w) it is spawned exactly there, e.g. to drop it. A prop's pose
is its upright frame on the table (``x``, ``y``, ``yaw_deg``; ``z`` defaults to the table top)
and its ``parameters`` override the prop kind's defaults. ``truth`` is the intended valid
construction, for tests and benchmarks; perception never reads it.

The built-in PDDL for a scenario is ``worlds/data/pddl/<domain>/domain.pddl`` and
``worlds/data/pddl/<domain>/<name>.pddl``, whose part symbols ``obj0 .. obj<n-1>`` stand for the
scenario's objects in file order (see :func:`part_binding`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.json_reader import JsonObject, read_json
from toolsmith.worlds.layout import TABLE_TOP_Z_M, is_on_table
from toolsmith.worlds.pose import Pose

DATA = Path(__file__).resolve().parent / "data"
SCENARIO_DIR = DATA / "scenarios"
PDDL_DIR = DATA / "pddl"
DEFAULT_SCENARIO = "cooking-flip-eggs"
"""The scenario ``toolsmith`` runs when none is named: fried eggs, ten candidate objects."""

DOMAIN_TOOLS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "woodworking": ("hit", "screw"),
        "cooking": ("flip", "scoop"),
        "cleaning": ("rake", "squeegee"),
    }
)
"""Each domain and the tool-use actions of its PDDL domain."""

ADAPT_TASKS: Mapping[str, Mapping[str, tuple[str, str]]] = MappingProxyType(
    {
        "woodworking": MappingProxyType({"fasten": ("hit", "screw")}),
        "cooking": MappingProxyType({"cook": ("flip", "scoop")}),
        "cleaning": MappingProxyType({"clean": ("rake", "squeegee")}),
    }
)
"""Each domain's adaptability tasks and the two tool-use actions either of which achieves one
(its problem: ``worlds/data/pddl/<domain>/adapt-<task>.pddl``)."""

ADAPT_USES: Mapping[str, tuple[str, str]] = MappingProxyType(
    {task: uses for tasks in ADAPT_TASKS.values() for task, uses in tasks.items()}
)
"""Every adaptability task -> its two tool-use actions (:data:`ADAPT_TASKS` without domains)."""

JsonValue = str | int | float | bool | None | tuple["JsonValue", ...] | Mapping[str, "JsonValue"]
"""A frozen JSON value: lists become tuples and objects read-only mappings."""

_NAME = re.compile(r"[a-z0-9]+(-[a-z0-9]+)*")
_TOP_FIELDS = ("name", "domain", "task", "objects", "props", "seed", "truth", "faults")
_POSE_FIELDS = ("x", "y", "z", "yaw_deg", "quaternion")


@dataclass(frozen=True)
class ScenarioTask:
    """What the robot must do: a tool-use action (or an adaptability task) and a description.

    Attributes:
        tool: The tool-use action, one of hit, screw, flip, scoop, rake, squeegee; or an
            adaptability task of :data:`ADAPT_TASKS` (fasten, cook, clean).
        description: One sentence for people, e.g. "Flip the egg over in the pan".
    """

    tool: str
    description: str

    @property
    def uses(self) -> tuple[str, ...]:
        """The tool-use actions that achieve the task: ``(tool,)``, or an adapt task's two."""
        return ADAPT_USES.get(self.tool, (self.tool,))

    @property
    def adaptive(self) -> bool:
        """Whether either of two tools achieves the task (an adaptability task)."""
        return self.tool in ADAPT_USES


@dataclass(frozen=True)
class PlacedObject:
    """A catalogue object at a pose on the table.

    Attributes:
        name: The catalogue name of the object.
        pose: Its pose in the world frame (origin at the centre of mass; m, xyzw).
        on_table: Whether the world lowers it to rest on the table top (``z`` was not given).
    """

    name: str
    pose: Pose
    on_table: bool = True


@dataclass(frozen=True)
class PropSpec:
    """A task prop: what it is, where it stands and its parameters.

    Attributes:
        kind: The prop kind, a name :mod:`worlds.props` knows (e.g. ``pan``, ``nail``).
        pose: The prop frame in the world: upright (a rotation about z only), origin on the
            supporting surface.
        parameters: Overrides of the kind's parameters (checked by :mod:`worlds.props`), as
            frozen JSON values.
    """

    kind: str
    pose: Pose
    parameters: Mapping[str, JsonValue] = field(default_factory=lambda: MappingProxyType({}))


@dataclass(frozen=True)
class Construction:
    """A tool made of two parts: the action part and the handle (grasp part).

    ``tool`` names the tool-use action it is built for where the task allows two (an
    adaptability task); None means the task's one tool.
    """

    action_part: str
    handle: str
    tool: str | None = None


@dataclass(frozen=True)
class SensorFaults:
    """Sensors that lie about some objects (the failure-injection experiments).

    Attributes:
        spectra: Object name -> the material whose spectrum the spectrometer reads on it.
        undeclared_magnets: Objects whose magnets are not declared to the robot (they are still
            in the world and still attach).
    """

    spectra: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    undeclared_magnets: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        """Freeze the mapping."""
        object.__setattr__(self, "spectra", MappingProxyType(dict(self.spectra)))

    def __bool__(self) -> bool:
        """Whether any sensor lies."""
        return bool(self.spectra or self.undeclared_magnets)

    def sensed_material(self, name: str, material: str) -> str:
        """Return the material whose spectrum is read on ``name`` (made of ``material``)."""
        return self.spectra.get(name, material)

    def to_json(self) -> dict[str, object]:
        """Return the ``faults`` entry of a scenario file."""
        return {"spectra": dict(self.spectra), "undeclared_magnets": list(self.undeclared_magnets)}


@dataclass(frozen=True)
class Scenario:
    """One tabletop task, validated on construction.

    Attributes:
        name: Lower-case words joined by hyphens, e.g. ``cooking-flip-eggs``.
        domain: ``woodworking``, ``cooking`` or ``cleaning``.
        task: The tool-use action and its description.
        objects: The candidate objects on the table, in file order; names are distinct.
        props: The task props.
        seed: Seed of everything random in the world built from it (camera noise, props).
        source: The file it was read from, None when built in code.
        truth: The intended valid construction, whose parts are among ``objects``; or None.
        faults: Sensors that lie about some objects (none by default).
    """

    name: str
    domain: str
    task: ScenarioTask
    objects: tuple[PlacedObject, ...]
    props: tuple[PropSpec, ...] = ()
    seed: int = 0
    source: Path | None = None
    truth: Construction | None = None
    faults: SensorFaults = field(default_factory=SensorFaults)

    def __post_init__(self) -> None:
        """Check the name, the domain and tool, distinct objects and the truth.

        Raises:
            ScenarioError: Naming the file (when known) and the field.
        """
        where = self.origin
        if not _NAME.fullmatch(self.name):
            raise ScenarioError(
                f"{where}: name: expected lower-case words joined by '-', got {self.name!r}"
            )
        if self.domain not in DOMAIN_TOOLS:
            raise ScenarioError(
                f"{where}: domain: expected one of {', '.join(DOMAIN_TOOLS)}, got {self.domain!r}"
            )
        tools = DOMAIN_TOOLS[self.domain]
        every_tool = [t for domain_tools in DOMAIN_TOOLS.values() for t in domain_tools]
        tools = (*tools, *ADAPT_TASKS[self.domain])
        every_tool = [*every_tool, *ADAPT_USES]
        if self.task.tool not in every_tool:
            raise ScenarioError(
                f"{where}: task.tool: expected one of {', '.join(every_tool)}, "
                f"got {self.task.tool!r}"
            )
        if self.task.tool not in tools:
            raise ScenarioError(
                f"{where}: task.tool: {self.task.tool!r} is not a {self.domain} "
                f"task (expected one of {', '.join(tools)})"
            )
        names = [o.name for o in self.objects]
        if len(names) < 2:
            raise ScenarioError(
                f"{where}: objects: expected at least 2 (a tool needs an action part and a "
                f"handle), got {len(names)}"
            )
        for i, name in enumerate(names):
            if name in names[:i]:
                raise ScenarioError(
                    f"{where}: objects[{i}].name: {name!r} is already objects[{names.index(name)}]"
                )
        if self.truth is not None:
            for key in ("action_part", "handle"):
                if getattr(self.truth, key) not in names:
                    raise ScenarioError(
                        f"{where}: truth.{key}: {getattr(self.truth, key)!r} is "
                        f"not among the objects"
                    )
            if self.truth.tool is not None and self.truth.tool not in self.task.uses:
                raise ScenarioError(
                    f"{where}: truth.tool: expected one of {', '.join(self.task.uses)}, "
                    f"got {self.truth.tool!r}"
                )
        self._check_faults(where, names)

    def _check_faults(self, where: str, names: list[str]) -> None:
        """Check that the faults name objects of the scenario and known materials."""
        from toolsmith.worlds.materials import MATERIALS

        for name, material in self.faults.spectra.items():
            if name not in names:
                raise ScenarioError(f"{where}: faults.spectra: {name!r} is not among the objects")
            if material not in MATERIALS:
                raise ScenarioError(
                    f"{where}: faults.spectra.{name}: expected one of "
                    f"{', '.join(MATERIALS)}, got {material!r}"
                )
        for i, name in enumerate(self.faults.undeclared_magnets):
            if name not in names:
                raise ScenarioError(
                    f"{where}: faults.undeclared_magnets[{i}]: {name!r} is not among the objects"
                )

    @property
    def origin(self) -> str:
        """Where the scenario came from, for messages: its file name, else ``scenario 'name'``."""
        return self.source.name if self.source else f"scenario {self.name!r}"

    @property
    def object_names(self) -> tuple[str, ...]:
        """The catalogue names of the objects, in file order."""
        return tuple(o.name for o in self.objects)


def builtin_scenarios() -> dict[str, Path]:
    """Return the built-in scenarios: name -> file, sorted by name."""
    return {path.stem: path for path in sorted(SCENARIO_DIR.glob("*.json"))}


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Read and validate a scenario file, or a built-in scenario by name.

    Args:
        path_or_name: A path to a ``.json`` file, or the name of a built-in scenario.

    Returns:
        The scenario.

    Raises:
        ScenarioError: Unknown name (the message lists the built-in ones), unreadable file or
            any malformed field (file and field path named, e.g.
            ``flip.json: objects[3].name: expected a non-empty string, got 7``).
    """
    text = str(path_or_name)
    builtins = builtin_scenarios()
    if isinstance(path_or_name, str) and text in builtins:
        path = builtins[text]
    elif isinstance(path_or_name, Path) or text.endswith(".json") or "/" in text:
        path = Path(path_or_name)
    else:
        raise ScenarioError(f"unknown scenario {text!r} (built-in: {', '.join(builtins)})")
    if not path.is_file():
        raise ScenarioError(f"{path}: no such scenario file")
    document = read_json(path)
    if not isinstance(document, dict):
        raise ScenarioError(f"{path.name}: expected a JSON object at the top, got {document!r}")
    top = JsonObject(document, path.name, "", _TOP_FIELDS)
    task = JsonObject(top.get("task"), path.name, "task", ("tool", "description"))
    seed = top.integer("seed", 0)
    if seed < 0:
        raise top.error("seed", f"expected an integer >= 0, got {seed}")
    return Scenario(
        name=top.string("name"),
        domain=top.string("domain"),
        task=ScenarioTask(task.string("tool"), task.string("description")),
        objects=tuple(_placed_object(top, i, raw) for i, raw in enumerate(top.array("objects"))),
        props=tuple(_prop(top, i, raw) for i, raw in enumerate(_props(top))),
        seed=seed,
        source=path,
        truth=_truth(top) if top.has("truth") else None,
        faults=_faults(top) if top.has("faults") else SensorFaults(),
    )


def _props(top: JsonObject) -> list[object]:
    """Return the optional ``props`` list."""
    return top.array("props") if top.has("props") else []


def _pose(obj: JsonObject) -> tuple[Pose, bool]:
    """Return the pose of an object or prop entry and whether it rests on the table."""
    x, y = obj.number("x"), obj.number("y")
    if not is_on_table(x, y):
        raise obj.error(None, f"x, y: ({x:g}, {y:g}) is off the table top")
    if obj.has("quaternion") and obj.has("yaw_deg"):
        raise obj.error("quaternion", "give either yaw_deg or quaternion, not both")
    if obj.has("quaternion"):
        qx, qy, qz, qw = obj.numbers("quaternion", 4)
        if math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw) < 1e-6:
            raise obj.error("quaternion", "expected a non-zero quaternion")
        quaternion = (qx, qy, qz, qw)
    else:
        yaw = math.radians(obj.number("yaw_deg", 0.0))
        quaternion = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
    z = obj.number("z", TABLE_TOP_Z_M)
    return Pose((x, y, z), quaternion), not obj.has("z")


def _placed_object(top: JsonObject, index: int, raw: object) -> PlacedObject:
    """Return ``objects[index]``."""
    obj = JsonObject(raw, top.file, f"objects[{index}]", ("name", *_POSE_FIELDS))
    pose, on_table = _pose(obj)
    return PlacedObject(obj.string("name"), pose, on_table)


def _prop(top: JsonObject, index: int, raw: object) -> PropSpec:
    """Return ``props[index]``."""
    fields = ("kind", "parameters", "x", "y", "z", "yaw_deg")
    obj = JsonObject(raw, top.file, f"props[{index}]", fields)
    pose, _ = _pose(obj)
    parameters = obj.data.get("parameters", {})
    if not isinstance(parameters, dict):
        raise obj.error("parameters", f"expected an object, got {parameters!r}")
    return PropSpec(obj.string("kind"), pose, _freeze_mapping(parameters))


def _truth(top: JsonObject) -> Construction:
    """Return the ``truth`` construction."""
    truth = JsonObject(top.get("truth"), top.file, "truth", ("action_part", "handle", "tool"))
    tool = truth.string("tool") if truth.has("tool") else None
    return Construction(truth.string("action_part"), truth.string("handle"), tool)


def _faults(top: JsonObject) -> SensorFaults:
    """Return the ``faults`` entry."""
    faults = JsonObject(top.get("faults"), top.file, "faults", ("spectra", "undeclared_magnets"))
    spectra = faults.data.get("spectra", {})
    if not isinstance(spectra, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in spectra.items()
    ):
        raise faults.error("spectra", f"expected an object of name -> material, got {spectra!r}")
    hidden = faults.data.get("undeclared_magnets", [])
    if not isinstance(hidden, list) or not all(isinstance(n, str) for n in hidden):
        raise faults.error("undeclared_magnets", f"expected a list of names, got {hidden!r}")
    return SensorFaults(spectra, tuple(hidden))


def _freeze(value: object) -> JsonValue:
    """Return a JSON value with lists as tuples and objects as read-only mappings."""
    if isinstance(value, dict):
        return _freeze_mapping(value)
    if isinstance(value, list):
        return tuple(_freeze(v) for v in value)
    if value is None or isinstance(value, str | int | float | bool):
        return value
    raise TypeError(f"not a JSON value: {value!r}")


def _freeze_mapping(data: Mapping[str, object]) -> Mapping[str, JsonValue]:
    """Return a read-only copy of a JSON object, frozen all the way down."""
    return MappingProxyType({key: _freeze(v) for key, v in data.items()})


def pddl_files(scenario: Scenario) -> tuple[Path, Path]:
    """Return the built-in PDDL domain and problem files of a scenario.

    Raises:
        ScenarioError: When either file is missing (both paths are named).
    """
    domain = PDDL_DIR / scenario.domain / "domain.pddl"
    problem = PDDL_DIR / scenario.domain / f"{scenario.name}.pddl"
    for path in (domain, problem):
        if not path.is_file():
            raise ScenarioError(f"scenario {scenario.name!r}: no PDDL file {path}")
    return domain, problem


def part_binding(scenario: Scenario) -> dict[str, str]:
    """Return the PDDL part symbols ``obj<i>`` -> catalogue names, in the scenario's order."""
    return {f"obj{i}": name for i, name in enumerate(scenario.object_names)}
