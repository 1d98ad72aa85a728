"""Scene-set manifests of the real benchmark: read, validate, and generate.

A manifest is one JSON file (format in ``../shared/data/README.md``): the tool, the domain, ten
object names bound to ``obj0 .. obj9`` in list order, the one construction that works
(``truth``), and optional point-cloud files.
"""

from __future__ import annotations

import json
import random
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from toolsmith.planner.errors import PlannerError, ScoreError
from toolsmith.planner.feature_score import TOOLS, is_attachable
from toolsmith.planner.files import read_text
from toolsmith.planner.score_table import TableScoreSource
from toolsmith.planner.task import Task

TOOL_DOMAINS = {
    "hit": "assembly",
    "screw": "assembly",
    "flip": "cooking",
    "scoop": "cooking",
    "rake": "cleaning",
    "squeegee": "cleaning",
}
"""The domain folder of each tool in the paper's PDDL layout."""


@dataclass(frozen=True)
class SceneSet:
    """One benchmark case.

    Attributes:
        name: The manifest's file name without ``.json``.
        tool: The tool action (``flip``, ...).
        domain: The domain folder name (``cooking``, ...).
        objects: Real object names bound to ``obj0``, ``obj1``, ... in order.
        truth: The working construction as (action part, handle).
        clouds: Object -> point-cloud file name (optional).
        source: The manifest's path.

    """

    name: str
    tool: str
    domain: str
    objects: tuple[str, ...]
    truth: tuple[str, str]
    clouds: Mapping[str, str] = field(default_factory=dict)
    source: str = "<manifest>"

    def __post_init__(self) -> None:
        """Check the tool, the object list and the truth."""
        where = self.source
        if self.tool not in TOOLS:
            raise ScoreError(
                f"{where}: tool: expected one of {', '.join(TOOLS)}, got {self.tool!r}"
            )
        if len(set(self.objects)) != len(self.objects):
            raise ScoreError(f"{where}: objects: names must be distinct")
        for i, part in enumerate(self.truth):
            if part not in self.objects:
                key = ("action_part", "handle")[i]
                raise ScoreError(f"{where}: truth.{key}: {part!r} is not in objects")

    @property
    def binding(self) -> dict[str, str]:
        """Planning symbol -> real name: ``obj0`` is the first object, and so on."""
        return {f"obj{i}": name for i, name in enumerate(self.objects)}


def _field(data: Mapping[str, object], key: str, kind: type, where: str) -> object:
    """Return ``data[key]`` checked to be of ``kind``, or raise naming the field."""
    if key not in data:
        raise ScoreError(f"{where}: missing field {key!r}")
    value = data[key]
    if not isinstance(value, kind):
        raise ScoreError(f"{where}: {key}: expected {kind.__name__}, got {type(value).__name__}")
    return value


def load_scene_set(path: str | Path) -> SceneSet:
    """Read and validate one manifest.

    Raises:
        ScoreError: The file is missing, not JSON, or a field is wrong (named in the message).

    """
    path = Path(path)
    if not path.exists():
        raise ScoreError(f"{path}: no such manifest")
    try:
        data = json.loads(read_text(path))
    except RecursionError:
        raise ScoreError(f"{path}: nested too deeply to read as JSON") from None
    except json.JSONDecodeError as exc:
        raise ScoreError(f"{path}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}") from None
    except PlannerError as exc:
        raise ScoreError(str(exc)) from None
    where = str(path)
    if not isinstance(data, dict):
        raise ScoreError(f"{where}: expected a JSON object")
    objects: list[object] = _field(data, "objects", list, where)  # type: ignore[assignment]
    for i, name in enumerate(objects):
        if not isinstance(name, str):
            raise ScoreError(f"{where}: objects[{i}]: expected a string, got {name!r}")
    truth = _field(data, "truth", dict, where)
    parts = [_field(truth, key, str, f"{where}: truth") for key in ("action_part", "handle")]  # type: ignore[arg-type]
    clouds = data.get("clouds", {})
    if not isinstance(clouds, dict):
        raise ScoreError(f"{where}: clouds: expected an object")
    return SceneSet(
        name=path.stem,
        tool=str(_field(data, "tool", str, where)),
        domain=str(_field(data, "domain", str, where)),
        objects=tuple(str(o) for o in objects),
        truth=(str(parts[0]), str(parts[1])),
        clouds={str(k): str(v) for k, v in clouds.items()},
        source=where,
    )


def task_parts(task: Task) -> tuple[str, ...]:
    """Return the part symbols a task's constructions join (``obj0``, ``obj1``, ...), in order."""
    symbols = {s for op in task.operators if op.construction_tool for s in op.args[:2]}
    return tuple(sorted(symbols, key=lambda s: (len(s), s)))


def check_scene_for_task(scene: SceneSet, task: Task, task_name: str | None = None) -> None:
    """Refuse a manifest that does not fit the task it is planned with.

    The manifest's tool must be one the task can build, and it must bind exactly the task's
    parts: as many objects as the task has part symbols, bound to ``obj0 .. objN-1``.

    Args:
        scene: The manifest.
        task: The grounded task it is used with.
        task_name: How messages name the task (default: ``the <tool> task``).

    Raises:
        ScoreError: Another tool, or another number of objects (the file and field named, e.g.
            ``flip_03.json: objects: 11 objects, the flip task takes 10 (obj0 .. obj9)``).
    """
    where = scene.source
    tools = sorted({op.construction_tool for op in task.operators if op.construction_tool})
    shown = task_name or f"the {scene.tool} task"
    if scene.tool not in tools:
        raise ScoreError(
            f"{where}: tool: {scene.tool!r}, but {shown} builds {', '.join(tools) or 'no tool'}"
        )
    parts = task_parts(task)
    if len(scene.objects) != len(parts):
        span = f" ({parts[0]} .. {parts[-1]})" if parts else ""
        raise ScoreError(
            f"{where}: objects: {len(scene.objects)} objects, {shown} takes {len(parts)}{span}"
        )
    unbound = [p for p in parts if p not in scene.binding]
    if unbound:
        raise ScoreError(
            f"{where}: objects: binds obj0 .. obj{len(parts) - 1}, but {shown}'s parts are "
            f"{', '.join(parts)}"
        )


def check_scene_scores(scene: SceneSet, scores: TableScoreSource) -> None:
    """Refuse a manifest naming an object the score tables lack.

    Raises:
        ScoreError: ``objects[i]`` has no row in a table (the manifest, the field and the table
            named).
    """
    for i, name in enumerate(scene.objects):
        try:
            scores.features(name)
        except ScoreError as exc:
            raise ScoreError(f"{scene.source}: objects[{i}]: {exc}") from None


def find_scene_sets(folder: str | Path) -> list[SceneSet]:
    """Read every ``*.json`` manifest under ``folder``, recursively, in path order.

    Raises:
        ScoreError: The folder is missing or holds no manifest, or a manifest is bad.

    """
    root = Path(folder)
    if not root.is_dir():
        raise ScoreError(f"{root}: no such folder of scene sets")
    paths = sorted(root.rglob("*.json"))
    if not paths:
        raise ScoreError(f"{root}: no *.json scene-set manifests found")
    return [load_scene_set(p) for p in paths]


def generate_scene_sets(
    scores: TableScoreSource, per_tool: int, seed: int, size: int = 10
) -> list[SceneSet]:
    """Draw benchmark cases from the objects of a score table.

    For each tool the working construction is drawn uniformly among the ordered pairs that can
    be attached by the paper's rule (attachment is physical; material and shape scores are
    sensor judgements and play no part in choosing it), and ``size - 2`` distractors are drawn
    from the other objects; the list is shuffled so the truth's position is random.

    Args:
        scores: The table whose objects are drawn.
        per_tool: Cases per tool.
        seed: Seed of the random draw.
        size: Objects per case (10 in the paper's tasks: ``obj0 .. obj9``).

    Returns:
        ``per_tool * 6`` cases named ``<tool>_<nn>``.

    """
    rng = random.Random(seed)
    names = sorted(scores.names)
    features = {n: scores.features(n) for n in names}
    sets = []
    for tool in TOOLS:
        pairs = [
            (x, y)
            for x in names
            for y in names
            if x != y and is_attachable(features[x], features[y])
        ]
        for k in range(per_tool):
            part, handle = rng.choice(pairs)
            others = rng.sample([n for n in names if n not in (part, handle)], size - 2)
            objects = [part, handle, *others]
            rng.shuffle(objects)
            sets.append(
                SceneSet(
                    f"{tool}_{k:02d}", tool, TOOL_DOMAINS[tool], tuple(objects), (part, handle)
                )
            )
    return sets


TextWriter = Callable[[Path, str], None]
"""Writes a text file whole: ``(path, text)``; its folder is created if needed. The planner
imports no file layer of its own, so a caller passes one (``toolsmith.worlds.files.write_atomic``
from the executive and the command line)."""


def write_scene_set(scene: SceneSet, folder: Path, write: TextWriter) -> Path:
    """Write ``scene`` as ``folder/<tool>/<name>.json`` through ``write`` and return the path.

    Args:
        scene: The scene set.
        folder: The folder of manifests.
        write: The writer (an atomic one, so that a full disk keeps the previous file).

    Returns:
        The file written.
    """
    path = folder / scene.tool / f"{scene.name}.json"
    data = {
        "tool": scene.tool,
        "domain": scene.domain,
        "objects": list(scene.objects),
        "truth": {"action_part": scene.truth[0], "handle": scene.truth[1]},
    }
    write(path, json.dumps(data, indent=1) + "\n")
    return path
