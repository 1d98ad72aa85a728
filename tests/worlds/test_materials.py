from __future__ import annotations

import pytest

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.materials import DATASET_MATERIALS, MATERIALS, Material, get_material


def test_every_material_is_documented_and_physical() -> None:
    expected = {"metal", "wood", "plastic", "paper", "foam", "ceramic", "organic"}
    assert set(MATERIALS) == expected
    assert set(DATASET_MATERIALS) <= expected
    for name, material in MATERIALS.items():
        assert material.name == name
        assert material.density_kg_m3 > 0 and material.lateral_friction > 0
        assert 0.0 <= material.restitution <= 1.0
        assert material.justification


def test_only_foam_and_paper_are_pierceable() -> None:
    pierceable = {name for name, material in MATERIALS.items() if material.pierceable}
    assert pierceable == {"foam", "paper"}


def test_densities_are_ordered_as_in_reality() -> None:
    density = {name: material.density_kg_m3 for name, material in MATERIALS.items()}
    assert density["foam"] < density["wood"] < density["plastic"] < density["ceramic"]
    assert density["ceramic"] < density["metal"]


def test_unknown_material_lists_valid_names() -> None:
    with pytest.raises(ScenarioError, match=r"unknown material 'glass' \(valid: ceramic, foam"):
        get_material("glass")


@pytest.mark.parametrize(
    ("field", "kwargs", "pattern"),
    [
        ("density", {"density_kg_m3": -1.0}, "density_kg_m3: expected a positive number"),
        ("restitution", {"restitution": 1.5}, r"restitution: expected \[0, 1\]"),
        ("rolling", {"rolling_friction": -0.1}, "rolling_friction: expected a number in"),
    ],
)
def test_material_validation(field: str, kwargs: dict[str, float], pattern: str) -> None:
    base = {
        "name": "test",
        "density_kg_m3": 1.0,
        "lateral_friction": 0.5,
        "restitution": 0.5,
        "rolling_friction": 0.0,
        "spinning_friction": 0.0,
        "pierceable": False,
        "justification": "test",
    }
    with pytest.raises(ScenarioError, match=pattern):
        Material(**{**base, **kwargs})  # type: ignore[arg-type]
