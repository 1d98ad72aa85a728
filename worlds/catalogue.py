"""The object catalogue: object specs loaded from ``worlds/data/objects/*.json`` and checked.

Each file holds ``{"objects": [...]}``. An object gives ``name``, ``kind``, ``material``,
``color_rgba`` and ``parts``; optionally ``mass_kg``, ``friction``, ``restitution``,
``pierceable`` (default from the material), ``magnets`` (list of [x, y, z] in m),
``grasp_tool`` (``{"jaw_width_m", "jaw_depth_m"}``), ``piercing_tool`` and ``core`` (default
true: one of the paper's 58 objects). A part is a primitive, ``{"shape": "box", "half_extents"}``,
``{"shape": "cylinder", "radius", "length"}`` or ``{"shape": "sphere", "radius"}``, or a
procedural ``{"builder": NAME, ...parameters}`` (see ``worlds.shapes.BUILDERS``); both take an
optional ``position`` (m) and ``quaternion`` (xyzw) in the authoring frame, primitives a ``role``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from types import MappingProxyType

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.foreign import FOREIGN_FILE, load_foreign, training_may_see
from toolsmith.worlds.json_reader import JsonObject, read_json
from toolsmith.worlds.materials import MATERIALS
from toolsmith.worlds.object_spec import KINDS, GraspTool, ObjectSpec, make_object_spec
from toolsmith.worlds.parts import IDENTITY, Box, Cylinder, Part, Quaternion, Sphere, Vector3
from toolsmith.worlds.shapes import BUILDERS, transformed

DEFAULT_FOLDER = Path(__file__).resolve().parent / "data" / "objects"
"""The built-in catalogue files."""

_OBJECT_FIELDS = (
    "name", "kind", "material", "color_rgba", "parts", "mass_kg", "friction", "restitution",
    "pierceable", "magnets", "grasp_tool", "piercing_tool", "core",
)  # fmt: skip
_PLACEMENT = ("position", "quaternion")
_SHAPE_FIELDS = {
    "box": ("half_extents",),
    "cylinder": ("radius", "length"),
    "sphere": ("radius",),
}


class Catalogue(Mapping[str, ObjectSpec]):
    """An immutable mapping from object name to ObjectSpec, in name order."""

    def __init__(self, specs: Mapping[str, ObjectSpec]) -> None:
        """Freeze ``specs``.

        Args:
            specs: Object specs by name.
        """
        self._specs: Mapping[str, ObjectSpec] = MappingProxyType(dict(sorted(specs.items())))

    def __getitem__(self, name: str) -> ObjectSpec:
        return self._specs[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._specs)

    def __len__(self) -> int:
        return len(self._specs)

    def spec(self, name: str) -> ObjectSpec:
        """Return the spec called ``name``.

        Raises:
            ScenarioError: If there is none (the message lists the known names).
        """
        if name not in self._specs:
            raise ScenarioError(f"unknown object {name!r} (known: {', '.join(self._specs)})")
        return self._specs[name]

    def names(self) -> tuple[str, ...]:
        """Return every object name, sorted."""
        return tuple(self._specs)

    def by_material(self) -> Mapping[str, tuple[ObjectSpec, ...]]:
        """Return the specs grouped by true material (materials with no object are left out)."""
        return self._group(lambda spec: spec.material)

    def by_kind(self) -> Mapping[str, tuple[ObjectSpec, ...]]:
        """Return the specs grouped by kind."""
        return self._group(lambda spec: spec.kind)

    def trainable(self) -> Catalogue:
        """Return the sub-catalogue a model's training data may hold (no test-only object)."""
        return Catalogue({name: spec for name, spec in self._specs.items()
                          if training_may_see(spec.family, spec.source)})  # fmt: skip

    def core(self) -> Catalogue:
        """Return the sub-catalogue of the paper's 58 dataset objects."""
        return Catalogue({name: spec for name, spec in self._specs.items() if spec.core})

    def _group(self, key: Callable[[ObjectSpec], str]) -> Mapping[str, tuple[ObjectSpec, ...]]:
        """Group the specs by ``key(spec)``."""
        groups: dict[str, list[ObjectSpec]] = {}
        for spec in self._specs.values():
            groups.setdefault(key(spec), []).append(spec)
        return MappingProxyType({k: tuple(v) for k, v in sorted(groups.items())})


def load_catalogue(folder: Path | None = None, foreign: bool = True) -> Catalogue:
    """Load and validate every ``*.json`` catalogue file in ``folder``, and the foreign objects.

    Args:
        folder: Folder of catalogue files; default the built-in ``worlds/data/objects``.
        foreign: Whether the foreign mesh objects (:func:`worlds.foreign.load_foreign`) join
            the built-in catalogue (never a catalogue from another folder).

    Returns:
        The catalogue.

    Raises:
        ScenarioError: On a malformed file, naming the file and the field path, e.g.
            ``objects.json: objects[3].parts[0].half_extents: expected 3 positive numbers``;
            on an unknown material or kind (listing the valid ones) or a duplicate name.
    """
    root = DEFAULT_FOLDER if folder is None else folder
    files = sorted(root.glob("*.json"))
    if not files:
        raise ScenarioError(f"{root}: no catalogue files (*.json)")
    specs: dict[str, ObjectSpec] = {}
    origin: dict[str, str] = {}
    for path in files:
        for where, spec in load_catalogue_file(path):
            if spec.name in specs:
                raise ScenarioError(
                    f"{path.name}: {where}.name: duplicate name {spec.name!r} "
                    f"(first in {origin[spec.name]})"
                )
            specs[spec.name] = spec
            origin[spec.name] = f"{path.name} {where}"
    if foreign and folder is None:
        for name, spec in load_foreign().items():
            if name in specs:
                raise ScenarioError(f"{FOREIGN_FILE.name}: duplicate name {name!r} "
                                    f"(first in {origin[name]})")  # fmt: skip
            specs[name] = spec
    return Catalogue(specs)


def load_catalogue_file(path: Path) -> list[tuple[str, ObjectSpec]]:
    """Load one catalogue file.

    Args:
        path: A JSON file ``{"objects": [...]}``.

    Returns:
        ``(field path, spec)`` per object, in file order.

    Raises:
        ScenarioError: On any malformed field (file and field path named).
    """
    top = JsonObject(read_json(path), path.name, "", ("objects",))
    entries = top.array("objects")
    return [
        (
            f"objects[{i}]",
            _parse_object(JsonObject(entry, path.name, f"objects[{i}]", _OBJECT_FIELDS)),
        )
        for i, entry in enumerate(entries)
    ]


def _parse_object(obj: JsonObject) -> ObjectSpec:
    """Turn one checked JSON object into an ObjectSpec."""
    name, kind, material = obj.string("name"), obj.string("kind"), obj.string("material")
    if kind not in KINDS:
        raise obj.error("kind", f"unknown kind {kind!r} (valid: {', '.join(KINDS)})")
    if material not in MATERIALS:
        valid = ", ".join(sorted(MATERIALS))
        raise obj.error("material", f"unknown material {material!r} (valid: {valid})")
    parts = _parse_parts(obj)
    magnets = obj.array("magnets") if obj.has("magnets") else []
    optional = {k: obj.number(k) for k in ("mass_kg", "friction", "restitution") if obj.has(k)}
    pierceable = obj.boolean("pierceable", False) if obj.has("pierceable") else None
    grasp_tool = _parse_grasp_tool(obj) if obj.has("grasp_tool") else None
    magnet_positions = [_vector(obj, f"magnets[{i}]", m) for i, m in enumerate(magnets)]
    rgba = _rgba(obj)
    piercing_tool, core = obj.boolean("piercing_tool", False), obj.boolean("core", True)
    try:
        return make_object_spec(
            name, kind, material, parts,
            mass_kg=optional.get("mass_kg"),
            friction=optional.get("friction"),
            restitution=optional.get("restitution"),
            pierceable=pierceable,
            magnets=magnet_positions,
            grasp_tool=grasp_tool,
            piercing_tool=piercing_tool,
            color_rgba=rgba,
            core=core,
        )  # fmt: skip
    except ScenarioError as exc:
        raise obj.nested(exc) from exc


def _parse_parts(obj: JsonObject) -> list[Part]:
    """Return the primitive parts of an object's ``parts`` list, builders expanded."""
    raw_parts = obj.array("parts")
    if not raw_parts:
        raise obj.error("parts", "expected at least one part")
    parts: list[Part] = []
    for j, raw in enumerate(raw_parts):
        parts.extend(_parse_part(raw, obj.file, obj.where(f"parts[{j}]")))
    return parts


def _vector(obj: JsonObject, key: str, value: object) -> tuple[float, float, float]:
    """Return ``value`` as an (x, y, z) tuple, naming ``key`` on error."""
    x, y, z = obj.numbers_in(value, key, 3)
    return (x, y, z)


def _rgba(obj: JsonObject) -> tuple[float, float, float, float]:
    """Return the ``color_rgba`` field."""
    r, g, b, a = obj.numbers("color_rgba", 4)
    if not all(0.0 <= c <= 1.0 for c in (r, g, b, a)):
        raise obj.error("color_rgba", f"expected 4 numbers in [0, 1], got {[r, g, b, a]}")
    return (r, g, b, a)


def _parse_grasp_tool(obj: JsonObject) -> GraspTool:
    """Return the ``grasp_tool`` field."""
    tool = JsonObject(
        obj.get("grasp_tool"), obj.file, obj.where("grasp_tool"), ("jaw_width_m", "jaw_depth_m")
    )
    try:
        return GraspTool(
            tool.number("jaw_width_m", positive=True), tool.number("jaw_depth_m", positive=True)
        )
    except ScenarioError as exc:
        raise tool.nested(exc) from exc


def _placement(part: JsonObject) -> tuple[Vector3, Quaternion]:
    """Return a part's optional position and quaternion."""
    position = _vector(part, "position", part.get("position")) if part.has("position") else None
    if not part.has("quaternion"):
        return position or (0.0, 0.0, 0.0), IDENTITY
    x, y, z, w = part.numbers("quaternion", 4)
    if not any((x, y, z, w)):
        raise part.error("quaternion", "expected a non-zero quaternion, got [0, 0, 0, 0]")
    return position or (0.0, 0.0, 0.0), (x, y, z, w)


def _parse_part(raw: object, file: str, path: str) -> tuple[Part, ...]:
    """Parse one part entry: a primitive or a builder call."""
    if isinstance(raw, dict) and "builder" in raw:
        return _parse_builder(raw, file, path)
    shape = raw.get("shape") if isinstance(raw, dict) else None
    if shape not in _SHAPE_FIELDS:
        probe = JsonObject(
            raw,
            file,
            path,
            ("shape", "builder", *_PLACEMENT, "role", "half_extents", "radius", "length"),
        )
        raise probe.error(
            "shape", f"expected one of box, cylinder, sphere (or a builder), got {shape!r}"
        )
    part = JsonObject(raw, file, path, ("shape", "role", *_PLACEMENT, *_SHAPE_FIELDS[str(shape)]))
    pos, quat = _placement(part)
    role = part.string("role", "")
    if shape == "box":
        hx, hy, hz = part.numbers("half_extents", 3, positive=True)
        return (Box(half_extents=(hx, hy, hz), position=pos, quaternion=quat, role=role),)
    radius = part.number("radius", positive=True)
    if shape == "sphere":
        return (Sphere(radius=radius, position=pos, quaternion=quat, role=role),)
    length = part.number("length", positive=True)
    return (Cylinder(radius=radius, length=length, position=pos, quaternion=quat, role=role),)


def _parse_builder(raw: dict[str, object], file: str, path: str) -> tuple[Part, ...]:
    """Expand a ``{"builder": NAME, ...}`` entry into primitive parts."""
    name = raw["builder"]
    if not isinstance(name, str) or name not in BUILDERS:
        raise ScenarioError(
            f"{file}: {path}.builder: unknown builder {name!r} (valid: {', '.join(BUILDERS)})"
        )
    builder = BUILDERS[name]
    entry = JsonObject(
        raw, file, path, ("builder", *_PLACEMENT, *builder.lengths, *builder.optional)
    )
    kwargs: dict[str, float | int] = {
        key: entry.number(key, positive=True) for key in builder.lengths
    }
    for key, default in builder.optional.items():
        kwargs[key] = (
            entry.integer(key, default)
            if isinstance(default, int)
            else entry.number(key, float(default))
        )
    position, quaternion = _placement(entry)
    try:
        parts = builder.function(**kwargs)
    except ScenarioError as exc:
        raise entry.nested(exc) from exc
    return transformed(parts, position, quaternion)
