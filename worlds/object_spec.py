"""Object specifications: geometry, true material, mass, contact constants and role hints.

The object frame has its origin at the centre of mass (``make_object_spec`` moves the parts
there), so a PyBullet base pose, which PyBullet reports at the centre of mass, is the object pose.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.materials import MATERIALS, get_material
from toolsmith.worlds.meshes import MeshGeometry
from toolsmith.worlds.parts import (
    Part,
    Vector3,
    centre_of_mass,
    local_aabb,
    total_volume,
    translated,
)

KINDS: tuple[str, ...] = (
    "flat", "square", "disc", "coin", "bowl", "cup", "comb", "toothed", "foam_block", "roll",
    "triangle", "stick", "cylinder", "handle", "pliers", "tongs", "screwdriver", "food", "box",
    "can",
)  # fmt: skip
"""Every object kind of the catalogue."""

FOREIGN_KINDS: tuple[str, ...] = ("tool_like", "everyday", "blob")
"""Kinds of the foreign mesh objects (:mod:`worlds.foreign`): a real tool, an everyday object,
a procedurally generated blob."""

FAMILIES: tuple[str, ...] = ("catalogue", "ycb", "pybullet_data")
"""Who made an object: this project's catalogue builders, the YCB set, the pybullet wheel."""

NAME_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
MIN_SIZE_M = 0.002
MAX_SIZE_M = 0.35
"""Bounds on an object's largest dimension: table-top objects a robot arm can pick."""


@dataclass(frozen=True)
class GraspTool:
    """Role hint of pliers and tongs: the opening between the jaws and their depth.

    Attributes:
        jaw_width_m: Gap between the open jaws (m): the thickest part they can clamp.
        jaw_depth_m: Length of the jaws along the tool (m): how far a part goes in.
    """

    jaw_width_m: float
    jaw_depth_m: float

    def __post_init__(self) -> None:
        """Reject non-positive or implausibly large jaws.

        Raises:
            ScenarioError: If a size is outside (0, 0.2] m.
        """
        for field, value in (("jaw_width_m", self.jaw_width_m), ("jaw_depth_m", self.jaw_depth_m)):
            if not (math.isfinite(value) and 0.0 < value <= 0.2):
                raise ScenarioError(f"{field}: expected a size in (0, 0.2] m, got {value}")


@dataclass(frozen=True)
class ObjectSpec:
    """One catalogue object, in its own frame (origin at the centre of mass).

    Attributes:
        name: Unique name (letters, digits, underscores).
        kind: One of ``KINDS``.
        material: True material, a key of ``worlds.materials.MATERIALS``.
        parts: Primitive parts in the object frame (m).
        mass_kg: Total mass (kg).
        friction: Lateral friction coefficient.
        restitution: Coefficient of restitution in [0, 1].
        pierceable: Whether a screwdriver can pierce it.
        magnets: Magnet positions (m, object frame); empty for most objects.
        grasp_tool: Jaw sizes for pliers and tongs, else None.
        piercing_tool: True for screwdrivers.
        color_rgba: Display colour, four numbers in [0, 1].
        core: True for the 58 objects of the paper's dataset, False for extra distractors.
        family: Who made it, one of :data:`FAMILIES`.
        mesh: For a foreign object, the meshes its body is built from (``parts`` are then
            stand-in boxes for its pieces); None for a catalogue object.
        source: For a foreign object, its URDF relative to its family's folder.
    """

    name: str
    kind: str
    material: str
    parts: tuple[Part, ...]
    mass_kg: float
    friction: float
    restitution: float
    pierceable: bool
    magnets: tuple[Vector3, ...] = ()
    grasp_tool: GraspTool | None = None
    piercing_tool: bool = False
    color_rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0)
    core: bool = True
    family: str = "catalogue"
    mesh: MeshGeometry | None = None
    source: str = ""

    def __post_init__(self) -> None:
        """Validate every field.

        Raises:
            ScenarioError: Naming the field and what was expected.
        """
        if not NAME_PATTERN.fullmatch(self.name):
            raise ScenarioError(
                f"name: expected letters, digits and underscores, got {self.name!r}"
            )
        if self.kind not in KINDS + FOREIGN_KINDS:
            valid = ", ".join(KINDS + FOREIGN_KINDS)
            raise ScenarioError(f"kind: unknown kind {self.kind!r} (valid: {valid})")
        if self.family not in FAMILIES:
            raise ScenarioError(f"family: expected one of {FAMILIES}, got {self.family!r}")
        if (self.mesh is None) != (self.family == "catalogue"):
            raise ScenarioError("mesh: a foreign object has meshes, a catalogue object none")
        if self.material not in MATERIALS:
            valid = ", ".join(sorted(MATERIALS))
            raise ScenarioError(f"material: unknown material {self.material!r} (valid: {valid})")
        self._check_geometry()
        self._check_constants()

    def _check_geometry(self) -> None:
        """Check parts, size, centring and magnets."""
        if not self.parts:
            raise ScenarioError("parts: expected at least one part")
        size = float(np.max(self.dimensions_m))
        if not MIN_SIZE_M <= size <= MAX_SIZE_M:
            raise ScenarioError(
                f"parts: largest dimension {size:.3f} m outside [{MIN_SIZE_M}, {MAX_SIZE_M}] m"
            )
        com = centre_of_mass(self.parts)
        if float(np.linalg.norm(com)) > 1e-6:
            raise ScenarioError(
                f"parts: centre of mass at {np.round(com, 4).tolist()}, expected the origin "
                "(build specs with make_object_spec)"
            )
        for i, magnet in enumerate(self.magnets):
            if len(magnet) != 3 or not all(math.isfinite(v) for v in magnet):
                raise ScenarioError(f"magnets[{i}]: expected 3 finite numbers, got {list(magnet)}")

    def _check_constants(self) -> None:
        """Check mass, contact constants and colour."""
        if not (math.isfinite(self.mass_kg) and self.mass_kg > 0.0):
            raise ScenarioError(f"mass_kg: expected a positive number, got {self.mass_kg}")
        if not (math.isfinite(self.friction) and self.friction > 0.0):
            raise ScenarioError(f"friction: expected a positive number, got {self.friction}")
        if not 0.0 <= self.restitution <= 1.0:
            raise ScenarioError(f"restitution: expected a number in [0, 1], got {self.restitution}")
        rgba = list(self.color_rgba)
        if len(rgba) != 4 or not all(0.0 <= c <= 1.0 for c in rgba):
            raise ScenarioError(f"color_rgba: expected 4 numbers in [0, 1], got {rgba}")

    @property
    def volume_m3(self) -> float:
        """Summed part volume (m^3)."""
        return total_volume(self.parts)

    @property
    def aabb_local(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(3,) lower and upper corners (m) of the parts' bounding box in the object frame."""
        return local_aabb(self.parts)

    @property
    def dimensions_m(self) -> NDArray[np.float64]:
        """(3,) side lengths (m) of the object-frame bounding box."""
        low, high = self.aabb_local
        return high - low

    def parts_with_role(self, role: str) -> tuple[Part, ...]:
        """Return the parts with role hint ``role`` (e.g. ``"handle"``, ``"jaw"``, ``"tip"``)."""
        return tuple(part for part in self.parts if part.role == role)


def make_object_spec(
    name: str,
    kind: str,
    material: str,
    parts: Sequence[Part],
    *,
    mass_kg: float | None = None,
    friction: float | None = None,
    restitution: float | None = None,
    pierceable: bool | None = None,
    magnets: Sequence[Vector3] = (),
    grasp_tool: GraspTool | None = None,
    piercing_tool: bool = False,
    color_rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0),
    core: bool = True,
    family: str = "catalogue",
    mesh: MeshGeometry | None = None,
    source: str = "",
) -> ObjectSpec:
    """Build an ObjectSpec: centre the parts and fill unset constants from the material.

    Args:
        name: Object name.
        kind: One of ``KINDS``.
        material: Material name.
        parts: Parts in an authoring frame; they and the magnets are moved so that the centre of
            mass is the origin.
        mass_kg: Mass; default density times summed part volume.
        friction: Default the material's lateral friction.
        restitution: Default the material's restitution.
        pierceable: Default the material's pierceability.
        magnets: Magnet positions in the authoring frame (m).
        grasp_tool: Jaw sizes for pliers and tongs.
        piercing_tool: True for screwdrivers.
        color_rgba: Display colour.
        core: Whether the object is one of the paper's 58.
        family: Who made it (:data:`FAMILIES`).
        mesh: A foreign object's meshes, their origin in the authoring frame; moved with the
            parts.
        source: A foreign object's URDF, relative to its family's folder.

    Returns:
        The validated spec.

    Raises:
        ScenarioError: On an unknown material or any invalid field.
    """
    props = get_material(material)
    if not parts:
        raise ScenarioError("parts: expected at least one part")
    com = centre_of_mass(parts)
    shift = (-float(com[0]), -float(com[1]), -float(com[2]))
    moved = tuple((m[0] + shift[0], m[1] + shift[1], m[2] + shift[2]) for m in magnets)
    return ObjectSpec(
        name=name,
        kind=kind,
        material=material,
        parts=translated(parts, shift),
        mass_kg=props.density_kg_m3 * total_volume(parts) if mass_kg is None else mass_kg,
        friction=props.lateral_friction if friction is None else friction,
        restitution=props.restitution if restitution is None else restitution,
        pierceable=props.pierceable if pierceable is None else pierceable,
        magnets=moved,
        grasp_tool=grasp_tool,
        piercing_tool=piercing_tool,
        color_rgba=color_rgba,
        core=core,
        family=family,
        mesh=None if mesh is None else _moved(mesh, shift),
        source=source,
    )


def _moved(mesh: MeshGeometry, shift: Vector3) -> MeshGeometry:
    """Return ``mesh`` with its origin moved by ``shift`` (m)."""
    x, y, z = mesh.origin
    origin = (x + shift[0], y + shift[1], z + shift[2])
    return MeshGeometry(mesh.collision_file, mesh.visual_file, mesh.scale, origin, mesh.orientation)
