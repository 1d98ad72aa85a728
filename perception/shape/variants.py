"""Procedural part-shape variants: builders with randomised dimensions, grouped in families.

Each *variant* builds one kind of part (a square plate, a bowl, a comb, a tin, ...) from a few
random dimensions with the builders of :mod:`worlds.shapes` and the primitives of
:mod:`worlds.parts`, so that synthetic shapes resemble the catalogue's kinds. Variants are grouped
in *families* (plates, tips, heads, foam, vessels, toothed, sticks, grasp tools, distractors).
Each builder also reports the geometric facts (:class:`perception.shape.labels.PartTraits`) that
the labels are derived from.

Whole variants are held out (:data:`HELD_OUT_VARIANTS`, one per family) so that validation
measures how a model does on shapes it never saw, not on new draws of familiar ones.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np

from toolsmith.perception.shape.labels import PartTraits
from toolsmith.worlds.parts import Box, Cylinder, Part, Sphere
from toolsmith.worlds.shapes import comb, ring, transformed, triangle, vessel

_LYING = (0.0, math.sqrt(0.5), 0.0, math.sqrt(0.5))
"""Quaternion that lays a cylinder's axis (local z) along x, flat on the table."""


@dataclass(frozen=True)
class Built:
    """What a variant builder returns: the parts in an authoring frame and their facts.

    Attributes:
        parts: Primitive parts (m), resting on their authored underside.
        kind: Catalogue kind of the part (a key of ``worlds.object_spec.KINDS``).
        material: A plausible material (does not affect labels or rendering).
        traits: Geometric facts for :func:`perception.shape.labels.part_labels`.
    """

    parts: tuple[Part, ...]
    kind: str
    material: str
    traits: PartTraits


VariantBuilder = Callable[[np.random.Generator], Built]
"""Draws one shape of a variant from a random generator."""


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    """Return one uniform draw in [lo, hi)."""
    return float(rng.uniform(lo, hi))


def _n(rng: np.random.Generator, lo: int, hi: int) -> int:
    """Return one uniform integer draw in [lo, hi]."""
    return int(rng.integers(lo, hi + 1))


def _box(
    sides: Sequence[float], position: Sequence[float] = (0.0, 0.0, 0.0), role: str = "body"
) -> Box:
    """Return a box of full side lengths ``sides`` (m) at ``position``."""
    x, y, z = (s / 2.0 for s in sides)
    px, py, pz = position
    return Box(half_extents=(x, y, z), position=(px, py, pz), role=role)


def _rod(radius: float, length: float, x: float = 0.0, role: str = "body") -> Cylinder:
    """Return a cylinder lying along x (flat on the table), centred at ``x``."""
    return Cylinder(
        radius=radius, length=length, position=(x, 0.0, 0.0), quaternion=_LYING, role=role
    )


def _any_face_down(rng: np.random.Generator, sides: Sequence[float]) -> tuple[float, ...]:
    """Return ``sides`` permuted so that a random face of a box rests on the table."""
    return tuple(float(s) for s in rng.permutation(np.asarray(sides)))


def _square_plate(rng: np.random.Generator) -> Built:
    """A square or near-square thin plate (metal square, cardboard, wood square)."""
    side, thick = _u(rng, 0.05, 0.11), _u(rng, 0.0015, 0.008)
    box = _box((side, side * _u(rng, 0.7, 1.0), thick), role="plate")
    return Built((box,), "square", "metal", PartTraits(straight_edge_m=side))


def _strip_plate(rng: np.random.Generator) -> Built:
    """A long flat piece (the red flat pieces)."""
    length = _u(rng, 0.08, 0.15)
    box = _box((length, _u(rng, 0.025, 0.05), _u(rng, 0.003, 0.009)), role="plate")
    return Built((box,), "flat", "foam", PartTraits(straight_edge_m=length))


def _disc_plate(rng: np.random.Generator) -> Built:
    """A thin disc (disc, wooden circle)."""
    disc = Cylinder(radius=_u(rng, 0.025, 0.055), length=_u(rng, 0.002, 0.008), role="plate")
    return Built((disc,), "disc", "metal", PartTraits())


def _triangle_plate(rng: np.random.Generator) -> Built:
    """A thin triangle (metal triangle): flat strips of :func:`worlds.shapes.triangle`."""
    base = _u(rng, 0.06, 0.13)
    parts = triangle(base, _u(rng, 0.05, 0.11), _u(rng, 0.002, 0.008))
    return Built(parts, "triangle", "metal", PartTraits(straight_edge_m=base))


def _coin(rng: np.random.Generator) -> Built:
    """A coin: a small thin disc whose rim fits a screw slot."""
    coin = Cylinder(radius=_u(rng, 0.008, 0.016), length=_u(rng, 0.001, 0.003), role="plate")
    return Built((coin,), "coin", "metal", PartTraits())


def _tab(rng: np.random.Generator) -> Built:
    """A small thin rectangular tab (plastic clip, key-like blank)."""
    length = _u(rng, 0.02, 0.05)
    box = _box((length, _u(rng, 0.006, 0.02), _u(rng, 0.0008, 0.003)), role="plate")
    return Built((box,), "flat", "plastic", PartTraits(straight_edge_m=length))


def _clip(rng: np.random.Generator) -> Built:
    """A hair clip: two thin narrow prongs joined by a hinge."""
    length, width, sheet = _u(rng, 0.04, 0.07), _u(rng, 0.005, 0.01), _u(rng, 0.0006, 0.0015)
    gap = _u(rng, 0.001, 0.003)
    top_z = 1.5 * sheet + gap
    parts = (
        _box((length, width, sheet), (0.0, 0.0, sheet / 2), "prong"),
        _box((0.93 * length, width, sheet), (0.035 * length, 0.0, top_z), "prong"),
        _box((0.004, width, 2 * sheet + gap), (-length / 2 + 0.002, 0.0, top_z / 2), "hinge"),
    )
    traits = PartTraits(straight_edge_m=length, tip_thickness_m=sheet, sheet_thickness_m=sheet)
    return Built(parts, "flat", "metal", traits)


def _screwdriver(rng: np.random.Generator) -> Built:
    """A screwdriver: a handle, a thin shaft and a flat tip (long, slender, with a thin tip)."""
    handle_len, shaft_len = _u(rng, 0.06, 0.11), _u(rng, 0.05, 0.11)
    tip_w, tip_t = _u(rng, 0.004, 0.009), _u(rng, 0.0008, 0.0016)
    parts = (
        _rod(_u(rng, 0.009, 0.016), handle_len, -handle_len / 2, "handle"),
        _rod(_u(rng, 0.0015, 0.003), shaft_len, shaft_len / 2, "shaft"),
        _box((0.008, tip_w, tip_t), (shaft_len + 0.004, 0.0, 0.0), "tip"),
    )
    traits = PartTraits(flat_face=0.5, tip_width_m=tip_w, tip_thickness_m=tip_t)
    return Built(parts, "screwdriver", "plastic", traits)


def _block(rng: np.random.Generator) -> Built:
    """A compact block resting on any face (wooden block, hammer-head-like metal block)."""
    sides = _any_face_down(rng, [_u(rng, 0.025, 0.075) for _ in range(3)])
    return Built((_box(sides),), "box", "wood", PartTraits(straight_edge_m=max(sides)))


def _thick_disc(rng: np.random.Generator) -> Built:
    """A thick disc lying on a face (puck, mallet-like head)."""
    disc = Cylinder(radius=_u(rng, 0.02, 0.04), length=_u(rng, 0.015, 0.04), role="body")
    return Built((disc,), "disc", "metal", PartTraits())


def _head_cylinder(rng: np.random.Generator) -> Built:
    """A short cylinder lying on its side (mallet head); a round side counts as a weak edge."""
    length = _u(rng, 0.04, 0.08)
    body = _rod(_u(rng, 0.012, 0.025), length)
    return Built((body,), "cylinder", "metal", PartTraits(straight_edge_m=0.6 * length))


def _thick_square(rng: np.random.Generator) -> Built:
    """A thick square slab (a flat hammer head)."""
    side = _u(rng, 0.04, 0.08)
    slab = _box((side, side * _u(rng, 0.8, 1.0), _u(rng, 0.01, 0.025)), role="plate")
    return Built((slab,), "square", "metal", PartTraits(straight_edge_m=side))


def _long_block(rng: np.random.Generator) -> Built:
    """A long foam block (sponge) with a long straight edge."""
    length = _u(rng, 0.08, 0.16)
    sides = (length, _u(rng, 0.03, 0.07), _u(rng, 0.012, 0.045))
    return Built((_box(sides),), "foam_block", "foam", PartTraits(straight_edge_m=length))


def _roll(rng: np.random.Generator) -> Built:
    """A foam roll lying on its side; its round profile makes a weak straight edge."""
    length = _u(rng, 0.1, 0.18)
    body = _rod(_u(rng, 0.02, 0.035), length)
    return Built((body,), "roll", "foam", PartTraits(straight_edge_m=0.6 * length))


def _wedge(rng: np.random.Generator) -> Built:
    """A thick foam triangle whose base is a long straight edge."""
    base = _u(rng, 0.08, 0.14)
    parts = triangle(base, _u(rng, 0.05, 0.1), _u(rng, 0.015, 0.04))
    return Built(parts, "triangle", "foam", PartTraits(straight_edge_m=base))


def _holed_block(rng: np.random.Generator) -> Built:
    """A square foam block with a hole: a 4-segment :func:`worlds.shapes.ring`."""
    outer = _u(rng, 0.03, 0.05)
    parts = ring(outer, outer * _u(rng, 0.3, 0.55), _u(rng, 0.02, 0.04), segments=4)
    return Built(parts, "foam_block", "foam", PartTraits(0.8, straight_edge_m=2 * outer))


def _open_vessel(
    rng: np.random.Generator,
    radius: float,
    height: float,
    flare_deg: float,
    segments: int,
    kind: str,
) -> Built:
    """Return a :func:`worlds.shapes.vessel` with its cavity depth and opening as traits."""
    wall, base = _u(rng, 0.002, 0.005), _u(rng, 0.002, 0.005)
    parts = vessel(radius, height, wall, base, segments, flare_deg)
    depth = height - base
    opening = 2.0 * (radius - wall + depth * math.tan(math.radians(flare_deg)))
    traits = PartTraits(0.3, cavity_depth_m=depth, opening_m=opening, sheet_thickness_m=wall)
    return Built(parts, kind, "plastic", traits)


def _bowl(rng: np.random.Generator) -> Built:
    """A round bowl with a flared wall."""
    radius, height = _u(rng, 0.035, 0.07), _u(rng, 0.03, 0.07)
    return _open_vessel(rng, radius, height, _u(rng, 15, 35), _n(rng, 10, 16), "bowl")


def _cup(rng: np.random.Generator) -> Built:
    """A cup: a deep vessel with a nearly vertical wall."""
    radius, height = _u(rng, 0.025, 0.045), _u(rng, 0.06, 0.11)
    return _open_vessel(rng, radius, height, _u(rng, 0, 10), _n(rng, 10, 14), "cup")


def _tray(rng: np.random.Generator) -> Built:
    """A square tray: a 4-sided vessel."""
    radius, height = _u(rng, 0.04, 0.07), _u(rng, 0.02, 0.05)
    return _open_vessel(rng, radius, height, _u(rng, 0, 15), 4, "bowl")


def _dish(rng: np.random.Generator) -> Built:
    """A shallow plate with a low flared rim (foam plate): barely concave."""
    radius, height = _u(rng, 0.05, 0.09), _u(rng, 0.01, 0.018)
    return _open_vessel(rng, radius, height, _u(rng, 30, 45), _n(rng, 14, 18), "disc")


def _toothed(
    rng: np.random.Generator, length: float, teeth: int, tooth_w: float, thick: float
) -> tuple[tuple[Part, ...], PartTraits]:
    """Return a :func:`worlds.shapes.comb` of the given size and its teeth as traits."""
    tooth_len = _u(rng, 0.015, 0.05 if thick > 0.007 else 0.035)
    spine = _u(rng, 0.01, 0.03)
    parts = comb(length, spine, thick, teeth, tooth_len, tooth_w)
    traits = PartTraits(
        straight_edge_m=length, teeth=teeth, tooth_length_m=tooth_len, teeth_span_m=length
    )
    return parts, traits


def _comb(rng: np.random.Generator) -> Built:
    """A comb: many thin teeth."""
    length, teeth = _u(rng, 0.08, 0.16), _n(rng, 8, 16)
    tooth_w = _u(rng, 0.002, min(0.005, 0.8 * length / teeth))
    parts, traits = _toothed(rng, length, teeth, tooth_w, _u(rng, 0.003, 0.007))
    return Built(parts, "comb", "wood", traits)


def _claw(rng: np.random.Generator) -> Built:
    """A claw or spread-tooth piece: few thick, long teeth."""
    length, teeth = _u(rng, 0.06, 0.12), _n(rng, 4, 7)
    tooth_w = _u(rng, 0.005, min(0.012, 0.8 * length / teeth))
    parts, traits = _toothed(rng, length, teeth, tooth_w, _u(rng, 0.008, 0.014))
    return Built(parts, "toothed", "plastic", traits)


def _fork(rng: np.random.Generator) -> Built:
    """A fork: a few teeth on a narrow head at the end of a long flat handle."""
    head, teeth, thick = _u(rng, 0.02, 0.03), _n(rng, 3, 4), _u(rng, 0.002, 0.004)
    tooth_len = _u(rng, 0.025, 0.04)
    teeth_parts = comb(head, 0.01, thick, teeth, tooth_len, _u(rng, 0.003, 0.004))
    # A -90 degree yaw turns the teeth from -y to -x, so the handle goes along +x.
    turned = transformed(teeth_parts, (0.0, 0.0, 0.0), (0.0, 0.0, -math.sqrt(0.5), math.sqrt(0.5)))
    handle_len = _u(rng, 0.08, 0.13)
    handle = _box((handle_len, _u(rng, 0.01, 0.016), thick), (0.005 + handle_len / 2, 0, 0))
    traits = PartTraits(teeth=teeth, tooth_length_m=tooth_len, teeth_span_m=head)
    return Built((*turned, handle), "toothed", "plastic", traits)


def _square_stick(rng: np.random.Generator) -> Built:
    """A square-section stick."""
    length, width = _u(rng, 0.1, 0.28), _u(rng, 0.012, 0.03)
    box = _box((length, width, width * _u(rng, 0.6, 1.0)), role="handle")
    return Built((box,), "stick", "wood", PartTraits(straight_edge_m=length))


def _round_stick(rng: np.random.Generator) -> Built:
    """A round handle lying on its side."""
    length = _u(rng, 0.1, 0.25)
    body = _rod(_u(rng, 0.006, 0.018), length, role="handle")
    return Built((body,), "handle", "plastic", PartTraits(straight_edge_m=0.6 * length))


def _thin_rod(rng: np.random.Generator) -> Built:
    """A thin rod (drill bit, skewer)."""
    length = _u(rng, 0.06, 0.14)
    body = _rod(_u(rng, 0.002, 0.006), length, role="shaft")
    return Built((body,), "stick", "metal", PartTraits(straight_edge_m=0.6 * length))


def _bladed_handle(rng: np.random.Generator) -> Built:
    """A thick handle with a short blade at one end (hair clippers)."""
    length, width, thick = _u(rng, 0.1, 0.16), _u(rng, 0.025, 0.035), _u(rng, 0.02, 0.03)
    parts = (
        _box((length, width, thick), role="handle"),
        _box((0.012, width, 0.008), (length / 2 + 0.006, 0.0, thick / 2 - 0.004), "blade"),
    )
    return Built(parts, "handle", "plastic", PartTraits(straight_edge_m=length))


def _pliers(rng: np.random.Generator) -> Built:
    """Pliers: a handle, a pivot and two short jaws."""
    handle_len, width, thick = _u(rng, 0.08, 0.12), _u(rng, 0.018, 0.028), _u(rng, 0.008, 0.014)
    jaw = _u(rng, 0.02, 0.035)
    parts = (
        _box((handle_len, width, thick), (-handle_len / 2, 0.0, 0.0), "handle"),
        _box((0.02, 1.3 * width, thick), (0.01, 0.0, 0.0), "pivot"),
        _box((jaw, 0.004, thick), (0.02 + jaw / 2, 0.5 * width, 0.0), "jaw"),
        _box((jaw, 0.004, thick), (0.02 + jaw / 2, -0.5 * width, 0.0), "jaw"),
    )
    return Built(parts, "pliers", "metal", PartTraits(straight_edge_m=handle_len))


def _tongs(rng: np.random.Generator) -> Built:
    """Tongs: a handle and two long arms ending in jaws."""
    handle_len, width, thick = _u(rng, 0.1, 0.16), _u(rng, 0.02, 0.028), _u(rng, 0.012, 0.018)
    arm, jaw, gap = _u(rng, 0.06, 0.1), _u(rng, 0.03, 0.06), _u(rng, 0.024, 0.04)
    parts: list[Part] = [_box((handle_len, width, thick), (-handle_len / 2, 0.0, 0.0), "handle")]
    for side in (0.5 * gap, -0.5 * gap):
        parts.append(_box((arm, 0.006, 0.75 * thick), (arm / 2, side, 0.0), "arm"))
        parts.append(_box((jaw, 0.006, 0.75 * thick), (arm + jaw / 2, side, 0.0), "jaw"))
    return Built(tuple(parts), "tongs", "plastic", PartTraits(straight_edge_m=handle_len))


def _closed_box(rng: np.random.Generator) -> Built:
    """A packaging box (gelatin, cereal) resting on any face."""
    length = _u(rng, 0.07, 0.16)
    width = _u(rng, 0.03, min(0.1, length))
    sides = _any_face_down(rng, (length, width, _u(rng, 0.025, min(width, 0.08))))
    return Built((_box(sides),), "box", "paper", PartTraits(straight_edge_m=length))


def _tin(rng: np.random.Generator) -> Built:
    """A standing tin can; its side line is a weak straight edge."""
    height = _u(rng, 0.04, 0.13)
    body = Cylinder(radius=_u(rng, 0.028, 0.05), length=height, role="body")
    return Built((body,), "can", "metal", PartTraits(straight_edge_m=0.5 * height))


def _ball(rng: np.random.Generator) -> Built:
    """A ball or round fruit: no flat face, no edge."""
    return Built((Sphere(radius=_u(rng, 0.02, 0.05)),), "food", "organic", PartTraits(0.0))


def _blob(rng: np.random.Generator) -> Built:
    """A lumpy food-like blob: a cluster of overlapping spheres resting on the table."""
    parts: list[Part] = []
    for _ in range(_n(rng, 3, 6)):
        radius = _u(rng, 0.015, 0.035)
        angle, reach = _u(rng, 0.0, 2 * math.pi), _u(rng, 0.0, 0.035)
        centre = (reach * math.cos(angle), reach * math.sin(angle), radius)
        parts.append(Sphere(radius=radius, position=centre))
    return Built(tuple(parts), "food", "organic", PartTraits(0.0))


def _donut(rng: np.random.Generator) -> Built:
    """A donut: a ring of :func:`worlds.shapes.ring`; no flat face to strike with."""
    outer = _u(rng, 0.03, 0.06)
    parts = ring(outer, outer * _u(rng, 0.3, 0.5), _u(rng, 0.015, 0.035), _n(rng, 8, 12))
    return Built(parts, "food", "plastic", PartTraits(0.3))


def _sausage(rng: np.random.Generator) -> Built:
    """A hot dog: two buns side by side and a sausage on top; its lumpy side is a poor edge."""
    length, radius = _u(rng, 0.1, 0.16), _u(rng, 0.01, 0.018)
    bun = _rod(radius, length, role="bun")
    sausage = _rod(0.75 * radius, 1.1 * length, role="sausage")
    parts = (
        bun,
        replace(bun, position=(0.0, 1.6 * radius, 0.0)),
        replace(sausage, position=(0.0, 0.8 * radius, radius)),
    )
    return Built(parts, "food", "plastic", PartTraits(0.2, straight_edge_m=0.3 * length))


def _bread(rng: np.random.Generator) -> Built:
    """A slice of bread: a slab with a rounded crown."""
    length, width, thick = _u(rng, 0.08, 0.11), _u(rng, 0.06, 0.09), _u(rng, 0.01, 0.02)
    crown = Cylinder(radius=length / 2, length=thick, position=(0.0, 0.4 * width, 0.0))
    parts = (_box((length, width, thick), role="slice"), crown)
    return Built(parts, "food", "organic", PartTraits(straight_edge_m=length))


@dataclass(frozen=True)
class Variant:
    """A named shape variant of a family.

    Attributes:
        name: Unique variant name.
        family: Family name, a key of :data:`FAMILIES`.
        build: Draws one shape.
        held_out: Whether it is kept out of training, for unseen-shape validation.
    """

    name: str
    family: str
    build: VariantBuilder
    held_out: bool = False


_VARIANT_LIST: tuple[Variant, ...] = (
    Variant("square_plate", "plate", _square_plate),
    Variant("strip_plate", "plate", _strip_plate),
    Variant("disc_plate", "plate", _disc_plate),
    Variant("triangle_plate", "plate", _triangle_plate, held_out=True),
    Variant("coin", "tip", _coin),
    Variant("tab", "tip", _tab),
    Variant("screwdriver", "tip", _screwdriver),
    Variant("clip", "tip", _clip, held_out=True),
    Variant("block", "head", _block),
    Variant("head_cylinder", "head", _head_cylinder),
    Variant("thick_square", "head", _thick_square),
    Variant("thick_disc", "head", _thick_disc, held_out=True),
    Variant("long_block", "foam", _long_block),
    Variant("roll", "foam", _roll),
    Variant("holed_block", "foam", _holed_block),
    Variant("wedge", "foam", _wedge, held_out=True),
    Variant("bowl", "vessel", _bowl),
    Variant("cup", "vessel", _cup),
    Variant("dish", "vessel", _dish),
    Variant("tray", "vessel", _tray, held_out=True),
    Variant("comb", "toothed", _comb),
    Variant("fork", "toothed", _fork),
    Variant("claw", "toothed", _claw, held_out=True),
    Variant("square_stick", "stick", _square_stick),
    Variant("thin_rod", "stick", _thin_rod),
    Variant("bladed_handle", "stick", _bladed_handle),
    Variant("round_stick", "stick", _round_stick, held_out=True),
    Variant("pliers", "grasp", _pliers),
    Variant("tongs", "grasp", _tongs, held_out=True),
    Variant("closed_box", "distractor", _closed_box),
    Variant("tin", "distractor", _tin),
    Variant("ball", "distractor", _ball),
    Variant("donut", "distractor", _donut),
    Variant("sausage", "distractor", _sausage),
    Variant("bread", "distractor", _bread),
    Variant("blob", "distractor", _blob, held_out=True),
)

VARIANTS: Mapping[str, Variant] = MappingProxyType({v.name: v for v in _VARIANT_LIST})
"""Every variant by name, in a fixed order."""

FAMILIES: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        family: tuple(v.name for v in _VARIANT_LIST if v.family == family)
        for family in dict.fromkeys(v.family for v in _VARIANT_LIST)
    }
)
"""Variant names by family: plate, tip, head, foam, vessel, toothed, stick, grasp, distractor."""

HELD_OUT_VARIANTS: frozenset[str] = frozenset(v.name for v in _VARIANT_LIST if v.held_out)
"""One variant per family, never trained on: triangle plates, clips, thick discs, wedges, trays,
claws, round sticks, tongs and blobs. Together they have positives for every output."""


def variant_names(held_out: bool | None = None) -> tuple[str, ...]:
    """Return the variant names, all of them or only the held-out (True) or seen (False) ones."""
    return tuple(name for name, v in VARIANTS.items() if held_out is None or v.held_out == held_out)
