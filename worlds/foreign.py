"""Foreign objects: meshes from the YCB set and the pybullet wheel, and which of them training sees.

``worlds/data/foreign/objects.json`` declares each one: ``name``, ``family`` (``ycb`` or
``pybullet_data``), ``urdf`` (relative to the family's folder), ``kind`` (one of
:data:`worlds.object_spec.FOREIGN_KINDS`), ``material``, and optionally ``pierceable`` (default
the material's), ``magnets``, ``color_rgba`` and ``rest_quaternion`` (x, y, z, w: the rotation
in which the object comes to rest when dropped as its mesh is authored; the object frame is
that resting frame, so it stands still where a scene places it). Geometry, mass and friction
come from the URDF and its meshes (:mod:`worlds.meshes`); nothing is guessed from a name.

The split between training and testing is fixed here, once for the project
(:func:`training_may_see`): the YCB objects and the pybullet wheel's everyday meshes are
test-only, never in any model's training data; ``random_urdfs/`` 000-499 may be used for
training and 500-999 are test-only. The declared ``random_urdfs`` blobs are 40 test-only ones
(a seeded sample of 500-999), for suites; suites draw their foreign objects only from test-only
objects (:func:`held_out_names`).
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path
from types import MappingProxyType

import pybullet_data

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.json_reader import JsonObject, read_json
from toolsmith.worlds.meshes import MeshGeometry, hull_boxes, read_urdf
from toolsmith.worlds.object_spec import FAMILIES, ObjectSpec, make_object_spec
from toolsmith.worlds.parts import Quaternion

logger = logging.getLogger(__name__)

FOREIGN_FILE = Path(__file__).resolve().parent / "data" / "foreign" / "objects.json"
"""The declarations of the foreign objects."""

YCB_FOLDER = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "meshes" / "ycb"
"""``../shared/data/meshes/ycb`` relative to the project root."""

TRAINING_RANDOM_URDFS = range(0, 500)
"""The ``random_urdfs/`` numbers training may use; 500-999 are test-only."""

_FIELDS = ("name", "family", "urdf", "kind", "material", "pierceable", "magnets", "color_rgba",
           "rest_quaternion")  # fmt: skip
_RANDOM_URDF = re.compile(r"random_urdfs/(\d{3})/")


_SHIPPED: dict[str, Path] = {}
"""Families this process reads from a folder of shipped copies (:func:`use_shipped_family`)."""

SHIPPED_FAMILIES = ("ycb",)
"""Families whose files live outside the installed package (``pybullet_data`` comes with the
pybullet wheel): a worker without the project's shared disk gets them shipped."""


def use_shipped_family(family: str, folder: Path) -> None:
    """Read ``family``'s files from ``folder`` from now on in this process.

    For a worker on a machine without ``../shared``: the driver ships the family's files and the
    worker writes them to ``folder``. Cached foreign objects are dropped, so the next
    :func:`load_foreign` reads them there.

    Args:
        family: One of :data:`SHIPPED_FAMILIES`.
        folder: Where the family's files were written (its ``urdf`` paths are relative to it).

    Raises:
        ScenarioError: On a family that is not shipped.
    """
    if family not in SHIPPED_FAMILIES:
        raise ScenarioError(f"family: expected one of {SHIPPED_FAMILIES}, got {family!r}")
    if _SHIPPED.get(family) != folder:
        _SHIPPED[family] = folder
        load_foreign.cache_clear()


def family_folder(family: str) -> Path:
    """Return the folder a family's ``urdf`` paths are relative to.

    Args:
        family: ``ycb`` or ``pybullet_data``.

    Raises:
        ScenarioError: On a family that is not foreign.
    """
    if family == "ycb":
        return _SHIPPED.get(family, YCB_FOLDER).resolve()
    if family == "pybullet_data":
        return Path(pybullet_data.getDataPath())
    raise ScenarioError(f"family: expected ycb or pybullet_data, got {family!r}")


def training_may_see(family: str, urdf: str = "") -> bool:
    """Return whether a model's training data may hold an object of ``family`` at ``urdf``.

    Catalogue objects and ``random_urdfs`` 000-499 may be seen; YCB objects, the pybullet
    wheel's everyday meshes and ``random_urdfs`` 500-999 are test-only.

    Args:
        family: ``catalogue``, ``ycb`` or ``pybullet_data``.
        urdf: The object's URDF relative to its family's folder ("" for the catalogue).

    Returns:
        True when training may see it.
    """
    if family == "catalogue":
        return True
    if family != "pybullet_data":
        return False
    number = _RANDOM_URDF.match(urdf)
    return number is not None and int(number.group(1)) in TRAINING_RANDOM_URDFS


@lru_cache(maxsize=4)
def load_foreign(path: Path = FOREIGN_FILE) -> Mapping[str, ObjectSpec]:
    """Load the declared foreign objects whose files are present.

    A family whose folder is absent (``../shared/data`` not beside the project) is left out,
    with a warning naming the folder.

    Returns:
        Object name -> spec, in file order.

    Raises:
        ScenarioError: On a malformed declaration or URDF (file and field named).
    """
    top = JsonObject(read_json(path), path.name, "", ("objects",))
    specs: dict[str, ObjectSpec] = {}
    missing: set[str] = set()
    for i, raw in enumerate(top.array("objects")):
        entry = JsonObject(raw, path.name, f"objects[{i}]", _FIELDS)
        family = entry.string("family")
        if family not in FAMILIES or family == "catalogue":
            raise entry.error("family", f"expected ycb or pybullet_data, got {family!r}")
        folder = family_folder(family)
        if not folder.is_dir():
            missing.add(str(folder))
            continue
        try:
            spec = _spec(entry, folder)
        except ScenarioError as exc:
            raise entry.nested(exc) from exc
        specs[spec.name] = spec
    for absent in sorted(missing):
        logger.warning("foreign objects left out: %s is absent", absent)
    return MappingProxyType(specs)


def missing_families(path: Path = FOREIGN_FILE) -> tuple[str, ...]:
    """Return the families declared in ``path`` whose folders are absent, sorted."""
    top = JsonObject(read_json(path), path.name, "", ("objects",))
    families = set()
    for i, raw in enumerate(top.array("objects")):
        families.add(JsonObject(raw, path.name, f"objects[{i}]", _FIELDS).string("family"))
    return tuple(sorted(f for f in families if not family_folder(f).is_dir()))


def _spec(entry: JsonObject, folder: Path) -> ObjectSpec:
    """Build one declared object's spec from its URDF and meshes."""
    relative = entry.string("urdf")
    urdf = read_urdf(folder / relative)
    rest = _rest_quaternion(entry)
    parts = hull_boxes(urdf.collision_file, urdf.scale, rest)
    geometry = MeshGeometry(str(urdf.collision_file), str(urdf.visual_file), urdf.scale,
                            (0.0, 0.0, 0.0), rest)  # fmt: skip
    magnets = []
    for k, raw in enumerate(entry.array("magnets") if entry.has("magnets") else []):
        x, y, z = entry.numbers_in(raw, f"magnets[{k}]", 3)
        magnets.append((x, y, z))
    rgba = urdf.rgba or (0.6, 0.6, 0.6, 1.0)
    if entry.has("color_rgba"):
        r, g, b, a = entry.numbers("color_rgba", 4)
        rgba = (r, g, b, a)
    return make_object_spec(
        entry.string("name"),
        entry.string("kind"),
        entry.string("material"),
        parts,
        mass_kg=urdf.mass_kg,
        friction=urdf.friction,
        pierceable=entry.boolean("pierceable", False) if entry.has("pierceable") else None,
        magnets=magnets,
        color_rgba=rgba,
        core=False,
        family=entry.string("family"),
        mesh=geometry,
        source=relative,
    )


def _rest_quaternion(entry: JsonObject) -> Quaternion:
    """Return the declared ``rest_quaternion`` (x, y, z, w), normalised; identity if absent."""
    if not entry.has("rest_quaternion"):
        return (0.0, 0.0, 0.0, 1.0)
    x, y, z, w = entry.numbers("rest_quaternion", 4)
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm < 1e-6:
        raise entry.error("rest_quaternion", "expected a non-zero quaternion")
    return (x / norm, y / norm, z / norm, w / norm)


def held_out_names(specs: Mapping[str, ObjectSpec]) -> tuple[str, ...]:
    """Return the names of the foreign objects no model may train on, sorted.

    Args:
        specs: Object specs by name (foreign ones among them).
    """
    return tuple(sorted(n for n, s in specs.items() if not training_may_see(s.family, s.source)))
