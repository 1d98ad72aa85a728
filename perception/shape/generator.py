"""Procedurally generated part shapes: a variant's draw as an object spec with its labels.

:func:`generate_shape` draws one shape of a variant of :mod:`perception.shape.variants`, turns
it into a catalogue-style object spec and labels it with
:func:`perception.shape.labels.part_labels` from its geometry alone. A shape depends only on the
seed, the variant and the draw, so any subset can be generated again in any order.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.shape.labels import OUTPUTS, PartTraits, part_labels
from toolsmith.perception.shape.variants import HELD_OUT_VARIANTS, VARIANTS
from toolsmith.worlds.object_spec import ObjectSpec, make_object_spec


@dataclass(frozen=True)
class GeneratedShape:
    """One procedurally generated part and its labels.

    Attributes:
        index: Position in the generated sequence; with the seed it determines the shape.
        family: Family name, a key of :data:`perception.shape.variants.FAMILIES`.
        variant: Variant name, a key of :data:`perception.shape.variants.VARIANTS`.
        spec: The part as a catalogue-style object spec (object frame at the centre of mass).
        traits: The geometric facts the labels were derived from.
        labels: Soft label in [0, 1] per output of :data:`perception.shape.labels.OUTPUTS`.
    """

    index: int
    family: str
    variant: str
    spec: ObjectSpec
    traits: PartTraits
    labels: Mapping[str, float]

    @property
    def held_out(self) -> bool:
        """Whether the shape's variant is held out for unseen-shape validation."""
        return self.variant in HELD_OUT_VARIANTS

    def label_vector(self) -> np.ndarray:
        """Return the (7,) float32 labels in ``OUTPUTS`` order."""
        return np.array([self.labels[name] for name in OUTPUTS], dtype=np.float32)


def generate_shape(variant: str, draw: int, seed: int, index: int = 0) -> GeneratedShape:
    """Draw one shape of a variant.

    The shape depends only on ``(seed, variant, draw)``, not on what else is generated.

    Args:
        variant: A key of :data:`perception.shape.variants.VARIANTS`.
        draw: Which draw of the variant (>= 0).
        seed: The generation seed.
        index: Recorded as :attr:`GeneratedShape.index`.

    Returns:
        The shape, its spec centred on its centre of mass, and its labels.

    Raises:
        PerceptionError: On an unknown variant (the message lists the valid ones) or a
            negative draw.
    """
    if variant not in VARIANTS:
        raise PerceptionError(f"unknown shape variant {variant!r} (valid: {', '.join(VARIANTS)})")
    if draw < 0:
        raise PerceptionError(f"generate_shape: draw: expected >= 0, got {draw}")
    entry = VARIANTS[variant]
    # crc32 of the name is stable across runs, unlike hash().
    rng = np.random.default_rng([seed, zlib.crc32(variant.encode()), draw])
    built = entry.build(rng)
    spec = make_object_spec(f"{variant}_{draw}", built.kind, built.material, built.parts)
    labels = part_labels(spec.dimensions_m, built.traits)
    return GeneratedShape(index, entry.family, variant, spec, built.traits, labels)


def generate_shapes(
    per_variant: int, seed: int, variants: Sequence[str] | None = None
) -> list[GeneratedShape]:
    """Draw ``per_variant`` shapes of each variant, variant-major, indexed in order.

    Args:
        per_variant: Draws per variant (>= 1).
        seed: The generation seed.
        variants: Which variants; default all of ``VARIANTS``.

    Returns:
        The shapes; ``shapes[i].index == i``.

    Raises:
        PerceptionError: If ``per_variant`` < 1 or a variant is unknown.
    """
    if per_variant < 1:
        raise PerceptionError(f"generate_shapes: per_variant: expected >= 1, got {per_variant}")
    names = tuple(VARIANTS) if variants is None else tuple(variants)
    jobs = [(name, draw) for name in names for draw in range(per_variant)]
    return [generate_shape(name, draw, seed, i) for i, (name, draw) in enumerate(jobs)]
