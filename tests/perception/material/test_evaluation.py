"""Tests of perception.material.evaluation: leave-one-object-out bookkeeping and one fold."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from types import MappingProxyType

import pytest

from toolsmith.perception.errors import SpectrumError
from toolsmith.perception.material.data import MATERIAL_CLASSES
from toolsmith.perception.material.evaluation import (
    LooReport,
    ObjectResult,
    catalogue_accuracy,
    evaluable_objects,
    evaluate_held_out,
    leave_one_object_out,
    report_to_json,
)
from toolsmith.perception.material.network import FAST_CONFIG
from toolsmith.perception.material.spectra import ScioTable, read_scio_csv
from toolsmith.perception.material.training import train_material_model
from toolsmith.worlds.spectrometer import Spectrometer


def _result(name: str, material: str, predicted: dict[str, int], pierce: int) -> ObjectResult:
    """Return a hand-made result of 10 scans."""
    counts = {c: predicted.get(c, 0) for c in MATERIAL_CLASSES}
    pierceable = {"foam", "paper"}
    return ObjectResult(
        object_name=name,
        material=material,
        scans=10,
        material_correct=counts[material],
        pierce_correct=pierce,
        pierce_from_material_correct=sum(
            n for c, n in counts.items() if (c in pierceable) == (material in pierceable)
        ),
        predicted=MappingProxyType(counts),
        mean_p_pierceable=0.5,
        train_seconds=1.5,
    )


def test_report_pools_scans_per_material_and_overall() -> None:
    report = LooReport(
        (
            _result("cup", "foam", {"foam": 10}, 9),
            _result("block", "foam", {"plastic": 6, "foam": 4}, 4),
            _result("mug", "ceramic", {"ceramic": 7, "paper": 3}, 7),
        ),
        seed=0,
    )
    overall = report.overall()
    assert (overall.objects, overall.scans) == (3, 30)
    assert overall.material == pytest.approx(21 / 30)
    assert overall.pierceable == pytest.approx(20 / 30)
    assert overall.pierceable_from_material == pytest.approx(21 / 30)
    assert overall.objects_majority_correct == 2
    foam = report.per_material()["foam"]
    assert foam.material == pytest.approx(0.7) and foam.objects_majority_correct == 1
    assert report.confusion()["foam"]["plastic"] == 6
    assert report.training_seconds() == pytest.approx(4.5)
    assert json.loads(json.dumps(report_to_json(report)))["per_material"]["ceramic"]["scans"] == 10


@pytest.fixture(scope="module")
def everyday(shared_data: Path) -> ScioTable:
    """The real everyday-object scans."""
    return read_scio_csv(shared_data / "scio" / "everyday_objects.csv")


def test_evaluable_objects_leave_out_skin(everyday: ScioTable) -> None:
    names = evaluable_objects(everyday)
    assert len(names) == 34 and "hand" not in names and "forearm" not in names
    with pytest.raises(SpectrumError, match=r"cannot hold out 'hand' \(objects of a class: "):
        evaluate_held_out(everyday, "hand", FAST_CONFIG, seed=0)


def test_one_fold_classifies_every_scan_of_the_held_out_object(everyday: ScioTable) -> None:
    report = leave_one_object_out(everyday, FAST_CONFIG, seed=0, objects=("styrofoam_cup",))
    (result,) = report.objects
    assert (result.object_name, result.material, result.scans) == ("styrofoam_cup", "foam", 10)
    assert sum(result.predicted.values()) == 10
    assert 0 <= result.material_correct <= 10 and 0.0 <= result.mean_p_pierceable <= 1.0


def test_catalogue_accuracy_covers_every_catalogue_material() -> None:
    config = replace(FAST_CONFIG, data=replace(FAST_CONFIG.data, real_scans_path=None))
    model, _ = train_material_model(config, seed=0)
    table = catalogue_accuracy(model, Spectrometer(scans_path=None, seed=5), readings_per_object=2)
    assert set(table) == {"plastic", "wood", "metal", "foam", "paper", "ceramic", "organic"}
    assert table["wood"]["objects"] == 12 and table["wood"]["readings"] == 24
    assert table["organic"]["material_accuracy"] == 0.0  # not a class
    assert table["metal"]["material_accuracy"] >= 0.8 and table["metal"]["pierce_accuracy"] >= 0.8
