from __future__ import annotations

import itertools

import numpy as np
import pytest

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.shape.generator import generate_shape, generate_shapes
from toolsmith.perception.shape.labels import OUTPUTS, PartTraits, part_labels
from toolsmith.perception.shape.variants import FAMILIES, HELD_OUT_VARIANTS, VARIANTS, variant_names
from toolsmith.worlds.object_spec import MAX_SIZE_M


def test_same_seed_same_shape_and_other_seed_differs() -> None:
    a, b = generate_shape("bowl", 3, seed=7), generate_shape("bowl", 3, seed=7)
    assert a.spec == b.spec and a.labels == b.labels
    c = generate_shape("bowl", 3, seed=8)
    assert c.spec.parts != a.spec.parts


def test_a_shape_does_not_depend_on_what_else_is_generated() -> None:
    shapes = generate_shapes(2, seed=1, variants=("coin", "comb"))
    assert [(s.variant, s.index) for s in shapes] == [
        ("coin", 0), ("coin", 1), ("comb", 2), ("comb", 3),
    ]  # fmt: skip
    alone = generate_shape("comb", 1, seed=1)
    assert alone.spec == shapes[3].spec and alone.labels == shapes[3].labels


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_every_variant_builds_valid_labelled_parts(variant: str) -> None:
    for draw in range(3):
        shape = generate_shape(variant, draw, seed=0)
        assert 0.002 <= float(np.max(shape.spec.dimensions_m)) <= MAX_SIZE_M
        assert set(shape.labels) == set(OUTPUTS)
        assert all(0.0 <= v <= 1.0 for v in shape.labels.values())
        assert shape.label_vector().dtype == np.float32
        assert shape.held_out == (variant in HELD_OUT_VARIANTS)


def test_labels_follow_geometry() -> None:
    stick = part_labels((0.2, 0.02, 0.02), PartTraits(straight_edge_m=0.2))
    assert stick["handle"] > 0.9 and max(stick[a] for a in OUTPUTS if a != "handle") < 0.1
    plate = part_labels((0.08, 0.08, 0.002), PartTraits(straight_edge_m=0.08))
    assert plate["flip"] > 0.9 and plate["hit"] > 0.9 and plate["squeegee"] < 0.3
    bowl = part_labels((0.12, 0.12, 0.05), PartTraits(0.3, cavity_depth_m=0.045, opening_m=0.11))
    assert bowl["scoop"] > 0.9 and bowl["hit"] == 0.0 and bowl["flip"] == 0.0
    comb = part_labels(
        (0.12, 0.045, 0.005),
        PartTraits(straight_edge_m=0.12, teeth=12, tooth_length_m=0.025, teeth_span_m=0.12),
    )
    assert comb["rake"] > 0.9 and comb["flip"] == 0.0 and comb["squeegee"] == 0.0
    sponge = part_labels((0.12, 0.07, 0.03), PartTraits(straight_edge_m=0.12))
    assert sponge["squeegee"] > 0.9 and sponge["handle"] == 0.0
    coin = part_labels((0.02, 0.02, 0.002), PartTraits())
    assert coin["screw"] > 0.9 and coin["hit"] == 0.0
    ball = part_labels((0.06, 0.06, 0.06), PartTraits(0.0))
    assert max(ball.values()) == 0.0
    block = part_labels((0.06, 0.05, 0.04), PartTraits(straight_edge_m=0.06))
    assert block["hit"] == 1.0


def test_handle_label_grows_with_length() -> None:
    labels = [part_labels((length, 0.02, 0.02), PartTraits())["handle"] for length in
              np.linspace(0.05, 0.14, 10)]  # fmt: skip
    assert labels[0] == 0.0 and labels[-1] == 1.0
    assert all(b >= a for a, b in itertools.pairwise(labels))


def test_variant_means_match_their_intended_use() -> None:
    expected = {
        "bowl": "scoop", "comb": "rake", "square_stick": "handle", "tab": "screw",
        "long_block": "squeegee", "thick_square": "hit", "disc_plate": "flip",
    }  # fmt: skip
    for variant, output in expected.items():
        shapes = generate_shapes(8, seed=2, variants=(variant,))
        assert np.mean([s.labels[output] for s in shapes]) > 0.6, (variant, output)
    balls = generate_shapes(8, seed=2, variants=("ball",))
    assert max(max(s.labels.values()) for s in balls) == 0.0


def test_one_variant_per_family_is_held_out_and_covers_every_output() -> None:
    for family, names in FAMILIES.items():
        assert sum(name in HELD_OUT_VARIANTS for name in names) == 1, family
    held = generate_shapes(10, seed=0, variants=variant_names(held_out=True))
    positives = np.array([s.label_vector() for s in held]) >= 0.5
    assert positives.any(axis=0).all(), dict(zip(OUTPUTS, positives.any(axis=0), strict=True))
    assert set(variant_names(True)) | set(variant_names(False)) == set(VARIANTS)


def test_bad_requests_raise() -> None:
    with pytest.raises(PerceptionError, match=r"unknown shape variant 'spoon' \(valid: .*bowl"):
        generate_shape("spoon", 0, seed=0)
    with pytest.raises(PerceptionError, match="draw: expected >= 0"):
        generate_shape("bowl", -1, seed=0)
    with pytest.raises(PerceptionError, match="per_variant: expected >= 1"):
        generate_shapes(0, seed=0)
    with pytest.raises(PerceptionError, match="flat_face"):
        PartTraits(flat_face=1.5)
