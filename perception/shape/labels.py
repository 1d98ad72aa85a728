"""Shape-fitness labels: the seven outputs and the geometric rules that set them.

Labels are soft probabilities for the seven outputs of :data:`OUTPUTS`, computed by
:func:`part_labels` from a shape's geometry alone (bounding box and a few facts each builder
knows, see :class:`PartTraits`), never from its family name; the rules and their reasons are in
:func:`part_labels`. Shape cannot see material, so a metal square and a cardboard one get the
same labels; material fitness is the material model's job. :func:`check_label_rows` checks a
(K, 7) label array against the inputs it belongs to.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from toolsmith.perception.errors import PerceptionError

OUTPUTS: tuple[str, ...] = ("hit", "screw", "scoop", "flip", "rake", "squeegee", "handle")
"""The seven shape-fitness outputs: the six action parts (hammer head, screwdriver tip, ladle bowl,
spatula blade, rake teeth, squeegee blade) and the grasp part (handle)."""


@dataclass(frozen=True)
class PartTraits:
    """Geometric facts about a shape beyond its bounding box, set by the variant that built it.

    Attributes:
        flat_face: How much of a flat face at least as wide as the part it has, in [0, 1]
            (1 for boxes, discs and cylinders, 0 for balls and blobs).
        straight_edge_m: Length of its longest straight edge (m); round profiles count less.
        cavity_depth_m: Depth of an open cavity (m), 0 for a solid.
        opening_m: Width of the cavity's opening (m).
        teeth: Number of teeth along an edge.
        tooth_length_m: Length of the teeth (m).
        teeth_span_m: Length of the edge the teeth stand on (m).
        tip_width_m: Width of its narrowest working end (m); None: the bounding box's middle side.
        tip_thickness_m: Thickness of that end (m); None: the bounding box's smallest side.
        sheet_thickness_m: Thickness of the sheet a flat or hollow part is made of (m); None:
            the bounding box's smallest side.
    """

    flat_face: float = 1.0
    straight_edge_m: float = 0.0
    cavity_depth_m: float = 0.0
    opening_m: float = 0.0
    teeth: int = 0
    tooth_length_m: float = 0.0
    teeth_span_m: float = 0.0
    tip_width_m: float | None = None
    tip_thickness_m: float | None = None
    sheet_thickness_m: float | None = None

    def __post_init__(self) -> None:
        """Reject negative lengths and a flatness outside [0, 1]."""
        if not 0.0 <= self.flat_face <= 1.0:
            raise PerceptionError(f"PartTraits: flat_face: expected [0, 1], got {self.flat_face}")
        for name in ("straight_edge_m", "cavity_depth_m", "opening_m", "tooth_length_m"):
            if getattr(self, name) < 0.0:
                raise PerceptionError(
                    f"PartTraits: {name}: expected >= 0, got {getattr(self, name)}"
                )


def _rise(x: float, lo: float, hi: float) -> float:
    """Return 0 below ``lo``, 1 above ``hi`` and a linear ramp between."""
    return float(min(1.0, max(0.0, (x - lo) / (hi - lo))))


def _fall(x: float, lo: float, hi: float) -> float:
    """Return 1 below ``lo``, 0 above ``hi`` and a linear ramp between."""
    return 1.0 - _rise(x, lo, hi)


def part_labels(
    dimensions_m: Sequence[float] | NDArray[np.float64], traits: PartTraits
) -> dict[str, float]:
    """Return the soft fitness labels that a part's geometry implies.

    With the sorted bounding-box sides ``L >= W >= T`` (m):

    - **hit** (hammer head): a compact body with a flat striking face, small enough to swing
      (``L`` up to 9-12 cm, ``W`` at least 2.5-4 cm, ``L / W`` at most 2-3), neither hollow nor
      toothed. Heaviness is the material's business, so thin metal squares qualify.
    - **screw** (screwdriver tip): a thin, narrow working end that fits a slot: tip thickness
      at most 3-6 mm and tip width 2-4 mm up to 2-3.5 cm (coins, tabs, clips, flat tips).
    - **scoop** (ladle bowl): an open cavity at least 1-2 cm deep with a 3.5-5 cm opening, not
      much deeper than wide (depth / opening up to 1-1.6) and at most 16-22 cm long.
    - **flip** (spatula blade): a flat, thin, wide sheet (sheet thickness at most 6-12 mm,
      ``W`` over 3-5 cm, ``L`` 4-6 cm up to 20-26 cm), shallow and without teeth.
    - **rake** (rake teeth): at least 3-4 teeth 1.2-2.5 cm long along an edge of 4-7 cm.
    - **squeegee** (squeegee blade): a long straight edge (5-8 cm) on a part broad enough to
      wipe with (``W`` over 3-5 cm, so sticks and pliers are not blades), best with some body
      behind it (``T`` over 6-15 mm; a thin sheet keeps a quarter), neither concave nor toothed.
    - **handle** (grasp part): long and slender: ``L`` 8-12 cm up to 30-34 cm, ``W`` 0.6-1.2 cm
      up to 3.5-5 cm and ``L / W`` over 3.5-5, not concave.

    Each range is a linear ramp from 0 to 1 (or 1 to 0), so labels near a bound are soft and a
    shape can suit several actions (a small block is both a hammer head and a squeegee).

    Args:
        dimensions_m: The (3,) bounding-box sides (m), any order.
        traits: What the builder knows beyond the box.

    Returns:
        A label in [0, 1] per output name of :data:`OUTPUTS`.
    """
    length, width, thick = sorted((float(d) for d in dimensions_m), reverse=True)
    toothless = _fall(traits.teeth, 1.5, 2.5)
    solid = _fall(traits.cavity_depth_m, 0.008, 0.015)
    sheet = thick if traits.sheet_thickness_m is None else traits.sheet_thickness_m
    tip_w = width if traits.tip_width_m is None else traits.tip_width_m
    tip_t = thick if traits.tip_thickness_m is None else traits.tip_thickness_m
    hit = _fall(length, 0.09, 0.12) * _rise(width, 0.025, 0.04) * _fall(length / width, 2.0, 3.0)
    screw = _fall(tip_t, 0.003, 0.006) * _fall(tip_w, 0.02, 0.035) * _rise(tip_w, 0.002, 0.004)
    scoop = _rise(traits.cavity_depth_m, 0.01, 0.02) * _rise(traits.opening_m, 0.035, 0.05)
    scoop *= _fall(traits.cavity_depth_m / max(traits.opening_m, 1e-6), 1.0, 1.6)
    flip = _fall(sheet, 0.006, 0.012) * _rise(width, 0.03, 0.05) * _rise(length, 0.04, 0.06)
    rake = _rise(traits.teeth, 2.5, 4.0) * _rise(traits.tooth_length_m, 0.012, 0.025)
    squeegee = _rise(traits.straight_edge_m, 0.05, 0.08) * _rise(width, 0.03, 0.05)
    squeegee *= 0.25 + 0.75 * _rise(thick, 0.006, 0.015)
    handle = _rise(length, 0.08, 0.12) * _fall(length, 0.30, 0.34) * _rise(width, 0.006, 0.012)
    handle *= _fall(width, 0.035, 0.05) * _rise(length / width, 3.5, 5.0)
    labels = {
        "hit": hit * traits.flat_face * toothless * solid,
        "screw": screw * _rise(length, 0.01, 0.02),
        "scoop": scoop * _fall(length, 0.16, 0.22),
        "flip": flip * _fall(length, 0.20, 0.26) * toothless * solid,
        "rake": rake * _rise(traits.teeth_span_m, 0.04, 0.07),
        "squeegee": squeegee * _fall(length, 0.20, 0.26) * toothless * solid,
        "handle": handle * solid,
    }
    return {name: round(float(labels[name]), 6) for name in OUTPUTS}


def check_label_rows(count: int, labels: NDArray[np.float32]) -> None:
    """Raise unless there are ``count`` > 0 rows and (count, 7) labels.

    Args:
        count: How many inputs (clouds, feature rows or predictions) the labels go with.
        labels: The labels, expected (count, 7) in :data:`OUTPUTS` order.

    Raises:
        PerceptionError: If ``count`` is 0 or the labels have another shape.
    """
    if count == 0 or labels.shape != (count, len(OUTPUTS)):
        raise PerceptionError(
            f"training data: expected K > 0 inputs and (K, {len(OUTPUTS)}) labels, "
            f"got {count} and {labels.shape}"
        )
