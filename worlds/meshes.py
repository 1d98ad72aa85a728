"""Mesh objects nobody here made: their URDF and OBJ files read, and boxes that stand in for them.

A foreign object (a YCB scan, a pybullet_data mesh) is a PyBullet body made from its own
collision and visual meshes (:func:`worlds.bodies.spawn_object`). What the rest of the world needs
from its geometry (centre of mass, inertia, bounding box, where a gripper may close) comes from
:func:`hull_boxes`: one box per convex piece of the collision mesh (a V-HACD decomposition has
several), each piece's bounding box in the mesh frame. Mass and friction are the URDF's.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.files import read_text
from toolsmith.worlds.parts import Box, Quaternion, Vector3, rotation_matrix

MIN_BOX_HALF_M = 0.001
"""Thinnest half side of a stand-in box (m): a flat convex piece still has some volume."""


@dataclass(frozen=True)
class UrdfMesh:
    """What a one-link URDF says about its body.

    Attributes:
        urdf: The URDF file.
        collision_file: The collision mesh (OBJ), resolved next to the URDF.
        visual_file: The visual mesh; the collision mesh when the named one is missing.
        scale: (x, y, z) mesh scale.
        mass_kg: The link's mass.
        friction: The contact's lateral friction (1.0 when the URDF gives none).
        rgba: The visual material's colour, or None.
    """

    urdf: Path
    collision_file: Path
    visual_file: Path
    scale: Vector3
    mass_kg: float
    friction: float
    rgba: tuple[float, float, float, float] | None


@dataclass(frozen=True)
class MeshGeometry:
    """How a mesh object's body is built, in its object frame (origin at the centre of mass).

    Attributes:
        collision_file: The collision OBJ.
        visual_file: The visual OBJ.
        scale: (x, y, z) mesh scale.
        origin: Where the mesh's own origin lies in the object frame (m).
        orientation: The mesh frame's rotation in the object frame (x, y, z, w): the declared
            resting rotation, so that the object stands as it comes to rest.
    """

    collision_file: str
    visual_file: str
    scale: Vector3
    origin: Vector3
    orientation: Quaternion = (0.0, 0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        """Check the scale and origin.

        Raises:
            ScenarioError: On a non-positive scale or a non-finite origin.
        """
        if len(self.scale) != 3 or not all(math.isfinite(s) and s > 0 for s in self.scale):
            raise ScenarioError(f"mesh scale: expected 3 positive numbers, got {self.scale}")
        if len(self.origin) != 3 or not all(math.isfinite(v) for v in self.origin):
            raise ScenarioError(f"mesh origin: expected 3 finite numbers, got {self.origin}")


def _floats(text: str | None, count: int, where: str) -> tuple[float, ...]:
    """Parse ``count`` space-separated numbers."""
    try:
        values = tuple(float(v) for v in (text or "").split())
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ScenarioError(f"{where}: expected {count} numbers, got {text!r}")
    return values


def _face(fields: list[str], count: int, where: str) -> list[int]:
    """Return a face line's 0-based vertex indices (negative ones count from the end)."""
    try:
        refs = [int(ref.split("/")[0]) for ref in fields[1:]]
    except ValueError:
        raise ScenarioError(f"{where}: expected vertex numbers, got {' '.join(fields)!r}") from None
    corners = [r - 1 if r > 0 else count + r for r in refs]
    if any(not 0 <= c < count for c in corners):
        raise ScenarioError(f"{where}: face names a vertex that is not there")
    return corners


def read_urdf(path: Path) -> UrdfMesh:
    """Read a one-link mesh URDF.

    Raises:
        ScenarioError: On a missing or malformed file, or a collision mesh that is not there
            (the file and element are named).
    """
    try:
        root = ElementTree.fromstring(read_text(path))
    except ElementTree.ParseError as exc:
        raise ScenarioError(f"{path}: not a URDF: {exc}") from exc
    link = root.find("link")
    mesh = link.find("collision/geometry/mesh") if link is not None else None
    if link is None or mesh is None or not mesh.get("filename"):
        raise ScenarioError(f"{path}: expected a link with a collision mesh")
    scale = _floats(mesh.get("scale", "1 1 1"), 3, f"{path}: collision mesh scale")
    collision = path.parent / str(mesh.get("filename"))
    if not collision.is_file():
        raise ScenarioError(f"{path}: collision mesh {collision.name} not found")
    visual_mesh = link.find("visual/geometry/mesh")
    visual = path.parent / str(visual_mesh.get("filename")) if visual_mesh is not None else None
    mass = link.find("inertial/mass")
    mass_kg = _floats(mass.get("value") if mass is not None else None, 1, f"{path}: mass")[0]
    if mass_kg <= 0:
        raise ScenarioError(f"{path}: mass: expected a positive number, got {mass_kg}")
    friction = link.find("contact/lateral_friction")
    mu = _floats(friction.get("value"), 1, f"{path}: friction")[0] if friction is not None else 1.0
    color = link.find("visual/material/color")
    rgba = _floats(color.get("rgba"), 4, f"{path}: colour") if color is not None else None
    return UrdfMesh(
        path,
        collision,
        visual if visual is not None and visual.is_file() else collision,
        (scale[0], scale[1], scale[2]),
        mass_kg,
        mu,
        (rgba[0], rgba[1], rgba[2], rgba[3]) if rgba is not None else None,
    )


@lru_cache(maxsize=256)
def read_obj_pieces(path: Path) -> tuple[NDArray[np.float64], ...]:
    """Return each object (``o``) or group (``g``) of an OBJ file as its (N, 3) vertices.

    Vertices are numbered over the whole file, so a piece is the set of vertices its faces use;
    a file with no faces gives one piece of all its vertices.

    Raises:
        ScenarioError: On a file with no vertices or a face naming a vertex that is not there.
    """
    vertices: list[tuple[float, float, float]] = []
    pieces: list[set[int]] = [set()]
    for number, line in enumerate(read_text(path).splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        if fields[0] == "v" and len(fields) >= 4:
            x, y, z = _floats(" ".join(fields[1:4]), 3, f"{path.name}:{number}")
            vertices.append((x, y, z))
        elif fields[0] in ("o", "g") and pieces[-1]:
            pieces.append(set())
        elif fields[0] == "f":
            pieces[-1].update(_face(fields, len(vertices), f"{path.name}:{number}"))
    if not vertices:
        raise ScenarioError(f"{path}: no vertices")
    table = np.asarray(vertices, dtype=np.float64)
    used = [sorted(piece) for piece in pieces if len(piece) >= 4]
    return tuple(table[i] for i in used) if used else (table,)


@lru_cache(maxsize=256)
def read_obj_triangles(path: Path) -> tuple[NDArray[np.float64], NDArray[np.int32]]:
    """Return an OBJ file's (N, 3) vertices and (M, 3) triangles (polygons fanned).

    PyBullet is given these arrays rather than the file so that it never reads the file's
    material library, whose texture images are not shipped (it would print a warning for each).

    Raises:
        ScenarioError: On a file with no triangles or a face naming a vertex that is not there.
    """
    vertices: list[tuple[float, float, float]] = []
    triangles: list[tuple[int, int, int]] = []
    for number, line in enumerate(read_text(path).splitlines(), start=1):
        fields = line.split()
        if fields[:1] == ["v"] and len(fields) >= 4:
            x, y, z = _floats(" ".join(fields[1:4]), 3, f"{path.name}:{number}")
            vertices.append((x, y, z))
        elif fields[:1] == ["f"]:
            corners = _face(fields, len(vertices), f"{path.name}:{number}")
            triangles.extend((corners[0], corners[k], corners[k + 1])
                             for k in range(1, len(corners) - 1))  # fmt: skip
    if not triangles:
        raise ScenarioError(f"{path}: no faces")
    return np.asarray(vertices, dtype=np.float64), np.asarray(triangles, dtype=np.int32)


def hull_boxes(
    path: Path, scale: Vector3, rotation: Quaternion = (0.0, 0.0, 0.0, 1.0)
) -> tuple[Box, ...]:
    """Return one box per convex piece of a collision mesh: the piece's bounding box, scaled.

    The boxes are axis-aligned in the rotated frame, so together they bound the mesh exactly:
    their bounding box is the mesh's.

    Args:
        path: The collision OBJ.
        scale: The URDF's mesh scale.
        rotation: The mesh frame's rotation in the frame the boxes are given in (x, y, z, w).

    Returns:
        Boxes (m), role ``"body"``.
    """
    boxes = []
    turn = rotation_matrix(rotation)
    for vertices in read_obj_pieces(path):
        scaled = (vertices * np.asarray(scale, dtype=np.float64)) @ turn.T
        low, high = scaled.min(axis=0), scaled.max(axis=0)
        centre = (low + high) / 2.0
        half = np.maximum((high - low) / 2.0, MIN_BOX_HALF_M)
        boxes.append(
            Box(
                half_extents=(float(half[0]), float(half[1]), float(half[2])),
                position=(float(centre[0]), float(centre[1]), float(centre[2])),
                role="body",
            )
        )
    return tuple(boxes)
