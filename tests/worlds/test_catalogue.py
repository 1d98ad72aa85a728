from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from toolsmith.worlds.catalogue import Catalogue, load_catalogue
from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.object_spec import KINDS, make_object_spec
from toolsmith.worlds.parts import Box, Cylinder, Part, Sphere, centre_of_mass

PAPER_COUNTS = {"metal": 11, "wood": 12, "plastic": 19, "paper": 2, "foam": 14}
GOOD_OBJECT = {
    "name": "plank",
    "kind": "flat",
    "material": "wood",
    "color_rgba": [0.5, 0.4, 0.3, 1.0],
    "parts": [{"shape": "box", "half_extents": [0.05, 0.02, 0.005]}],
}


@pytest.fixture(scope="module")
def catalogue() -> Catalogue:
    return load_catalogue(
        foreign=False
    )  # the built-in catalogue as designed; foreign: test_foreign


def write_catalogue(folder: Path, objects: list[object], name: str = "objects.json") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_text(json.dumps({"objects": objects}))
    return folder


def test_core_counts_match_the_paper(catalogue: Catalogue) -> None:
    core = catalogue.core()
    assert len(core) == 58
    assert {m: len(specs) for m, specs in core.by_material().items()} == PAPER_COUNTS
    assert len(catalogue) > 58  # extra distractors


def test_every_kind_is_present(catalogue: Catalogue) -> None:
    assert set(catalogue.by_kind()) == set(KINDS)
    assert set(catalogue.core().by_kind()) == set(KINDS)


def test_paper_object_names_are_present(catalogue: Catalogue) -> None:
    for name in ("metal_square", "tongs", "yellow_foam", "screwdriver_large", "beans_tin"):
        assert catalogue[name].core


def test_sizes_are_table_top_and_handles_fit_the_gripper(catalogue: Catalogue) -> None:
    for spec in catalogue.values():
        dims = spec.dimensions_m
        assert 0.02 <= dims.max() <= 0.3, spec.name
        if spec.kind in ("stick", "handle", "cylinder"):
            assert np.sort(dims)[1] <= 0.035, spec.name
        for handle in spec.parts_with_role("handle"):
            if isinstance(handle, Cylinder):
                assert 2 * handle.radius <= 0.035, spec.name


def test_pierceability_follows_material(catalogue: Catalogue) -> None:
    for spec in catalogue.values():
        assert spec.pierceable == (spec.material in ("foam", "paper")), spec.name


def test_tools_carry_their_role_hints(catalogue: Catalogue) -> None:
    grasping = {s.name for s in catalogue.values() if s.grasp_tool is not None}
    piercing = {s.name for s in catalogue.values() if s.piercing_tool}
    assert grasping == {"pliers", "tongs"}
    assert piercing == {"screwdriver_large", "screwdriver_small"}
    for name in sorted(grasping):
        spec = catalogue[name]
        assert spec.grasp_tool is not None
        jaws = [j for j in spec.parts_with_role("jaw") if isinstance(j, Box)]
        assert len(jaws) == 2
        inner = [abs(j.position[1]) - j.half_extents[1] for j in jaws]
        assert inner[0] * 2 == pytest.approx(spec.grasp_tool.jaw_width_m)
        assert 2 * jaws[0].half_extents[0] == pytest.approx(spec.grasp_tool.jaw_depth_m)
    for name in sorted(piercing):
        roles = {part.role for part in catalogue[name].parts}
        assert {"handle", "shaft", "tip"} <= roles


def test_magnets_as_in_the_paper(catalogue: Catalogue) -> None:
    magnets = {name: len(spec.magnets) for name, spec in catalogue.items() if spec.magnets}
    assert magnets["red_flat_piece_2mag"] == 2 and magnets["red_cylinder_magnetic"] == 2
    assert magnets["wood_long_endPoint"] == 1 and magnets["metal_square"] == 1
    assert 10 <= len(magnets) <= 20
    for name in magnets:
        low, high = catalogue[name].aabb_local
        for magnet in catalogue[name].magnets:
            assert np.all(np.array(magnet) >= low - 1e-9) and np.all(
                np.array(magnet) <= high + 1e-9
            )


def test_specs_are_centred_and_mass_is_density_times_volume(catalogue: Catalogue) -> None:
    for spec in catalogue.values():
        assert np.linalg.norm(centre_of_mass(spec.parts)) < 1e-9
    square = catalogue["metal_square"]
    assert square.mass_kg == pytest.approx(0.08 * 0.08 * 0.003 * 7800.0)
    assert catalogue["beans_tin"].mass_kg == pytest.approx(0.45)  # given in the file


def test_make_object_spec_moves_parts_and_magnets_to_the_centre_of_mass() -> None:
    parts: list[Part] = [
        Box(half_extents=(0.01, 0.01, 0.01)),
        Sphere(radius=0.01, position=(0.1, 0.0, 0.0)),
    ]
    spec = make_object_spec("thing", "box", "plastic", parts, magnets=[(0.0, 0.0, 0.0)])
    com_x = (0.1 * parts[1].volume_m3) / (parts[0].volume_m3 + parts[1].volume_m3)
    assert spec.parts[0].position[0] == pytest.approx(-com_x)
    assert spec.magnets[0][0] == pytest.approx(-com_x)
    assert spec.friction == 0.35 and not spec.pierceable


def test_catalogue_is_immutable(catalogue: Catalogue) -> None:
    with pytest.raises(TypeError):
        catalogue["x"] = catalogue["coin"]  # type: ignore[index]
    with pytest.raises(ScenarioError, match=r"unknown object 'nope' \(known: apple"):
        catalogue.spec("nope")
    assert catalogue.names() == tuple(sorted(catalogue))


def test_good_custom_file_loads(tmp_path: Path) -> None:
    cat = load_catalogue(write_catalogue(tmp_path, [GOOD_OBJECT]))
    assert cat.names() == ("plank",)
    assert math.isclose(cat["plank"].mass_kg, 0.1 * 0.04 * 0.01 * 650.0)


@pytest.mark.parametrize(
    ("change", "pattern"),
    [
        (
            {"parts": [{"shape": "box", "half_extents": [0.1, -1]}]},
            r"objects\.json: objects\[0\]\.parts\[0\]\.half_extents: "
            r"expected 3 positive numbers, got \[0\.1, -1\]",
        ),
        (
            {"material": "glass"},
            r"objects\.json: objects\[0\]\.material: unknown material 'glass' "
            r"\(valid: ceramic, foam, metal, organic, paper, plastic, wood\)",
        ),
        ({"kind": "spoon"}, r"objects\[0\]\.kind: unknown kind 'spoon' \(valid: flat, square"),
        ({"colour": [1, 0, 0, 1]}, r"objects\[0\]\.colour: unknown field \(allowed: "),
        ({"color_rgba": [1, 0, 0]}, r"objects\[0\]\.color_rgba: expected 4 numbers, got"),
        ({"name": 7}, r"objects\[0\]\.name: expected a non-empty string, got 7"),
        ({"parts": []}, r"objects\[0\]\.parts: expected at least one part"),
        ({"parts": [{"shape": "cone"}]}, r"parts\[0\]\.shape: expected one of box, cylinder"),
        (
            {"parts": [{"shape": "sphere", "radius": 2.0}]},
            r"objects\[0\]\.parts: largest dimension",
        ),
        ({"parts": [{"builder": "tube"}]}, r"parts\[0\]\.builder: unknown builder 'tube' \(valid:"),
        (
            {
                "parts": [
                    {"builder": "ring", "outer_radius": 0.02, "inner_radius": 0.03, "height": 0.01}
                ]
            },
            r"objects\[0\]\.parts\[0\]\.inner_radius: expected in \(0, 0\.02\), got 0\.03",
        ),
        (
            {"parts": [{"builder": "ring", "outer_radius": 0.02, "height": 0.01}]},
            r"objects\[0\]\.parts\[0\]\.inner_radius: missing required field",
        ),
        ({"magnets": [[0, 0]]}, r"objects\[0\]\.magnets\[0\]: expected 3 numbers, got \[0, 0\]"),
        (
            {"grasp_tool": {"jaw_width_m": 0.5, "jaw_depth_m": 0.02}},
            r"grasp_tool\.jaw_width_m: expected a size",
        ),
        ({"mass_kg": 0}, r"objects\[0\]\.mass_kg: expected a positive number, got 0"),
        ({"pierceable": "yes"}, r"objects\[0\]\.pierceable: expected true or false"),
    ],
)
def test_validation_errors_name_file_and_field(
    tmp_path: Path, change: dict[str, object], pattern: str
) -> None:
    folder = write_catalogue(tmp_path, [{**GOOD_OBJECT, **change}])
    with pytest.raises(ScenarioError, match=pattern):
        load_catalogue(folder)


def test_duplicate_names_across_files(tmp_path: Path) -> None:
    write_catalogue(tmp_path, [GOOD_OBJECT], "a.json")
    write_catalogue(tmp_path, [GOOD_OBJECT], "b.json")
    with pytest.raises(
        ScenarioError,
        match=r"b\.json: objects\[0\]\.name: duplicate name 'plank' \(first in a\.json",
    ):
        load_catalogue(tmp_path)


def test_invalid_json_and_empty_folder(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="no catalogue files"):
        load_catalogue(tmp_path)
    (tmp_path / "bad.json").write_text('{"objects": [')
    with pytest.raises(ScenarioError, match=r"bad\.json:1:\d+: invalid JSON"):
        load_catalogue(tmp_path)
    (tmp_path / "bad.json").write_text('{"things": []}')
    with pytest.raises(
        ScenarioError, match=r"bad\.json: things: unknown field \(allowed: objects\)"
    ):
        load_catalogue(tmp_path)


def test_kind_counts_are_reported(catalogue: Catalogue) -> None:
    counts = Counter(spec.kind for spec in catalogue.values())
    assert counts["bowl"] >= 2 and counts["screwdriver"] == 2 and counts["food"] >= 5
