"""``toolsmith features`` (and later ``score``/``train``) from the command line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from toolsmith.executive.cli.main import main
from toolsmith.perception.io.esf_csv import read_features_csv
from toolsmith.perception.io.ply import write_ply
from toolsmith.planner.score_table import TableScoreSource


def _clouds(folder: Path) -> None:
    rng = np.random.default_rng(0)
    folder.mkdir()
    write_ply(folder / "box.ply", rng.uniform(-0.05, 0.05, (800, 3)) * [1.0, 0.5, 0.2])
    write_ply(folder / "rod.ply", rng.uniform(-0.05, 0.05, (600, 3)) * [3.0, 0.1, 0.1], binary=True)


def test_features_writes_one_row_per_cloud(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _clouds(tmp_path / "clouds")
    out = tmp_path / "esf.csv"
    assert main(["features", "--clouds", str(tmp_path / "clouds"), "--out", str(out)]) == 0
    rows = read_features_csv(out)
    assert [r.name for r in rows] == ["box.ply", "rod.ply"]
    assert all(r.features.shape == (640,) for r in rows)
    assert not np.allclose(rows[0].features, rows[1].features)
    assert "2 clouds" in capsys.readouterr().out


def test_features_bad_input_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(["features", "--clouds", str(tmp_path / "none"), "--out", str(tmp_path / "o.csv")])
        == 2
    )
    assert "none: not a folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert (
        main(["features", "--clouds", str(tmp_path / "empty"), "--out", str(tmp_path / "o.csv")])
        == 2
    )
    assert "no .ply files" in capsys.readouterr().err
    _clouds(tmp_path / "clouds")
    bad_out = str(tmp_path / "missing" / "o.csv")
    assert main(["features", "--clouds", str(tmp_path / "clouds"), "--out", bad_out]) == 2
    assert "no such folder" in capsys.readouterr().err


def _score(tmp_path: Path, clouds: Path, spectra: Path, models: Path, *extra: str) -> int:
    argv = ["score", "--clouds", str(clouds), "--spectra", str(spectra)]
    return main([*argv, "--models", str(models), "--out", str(tmp_path / "scores"), *extra])


def test_score_writes_the_five_tables_the_planner_reads(
    tmp_path: Path, shared_data: Path, fast_models: Path
) -> None:
    scans = shared_data / "real_scans"
    magnets = tmp_path / "magnets.csv"
    names = sorted(p.stem for p in scans.glob("*.ply"))
    magnets.write_text(
        "Name,magnets\n" + "".join(f"{n}.ply,{i % 2}\n" for i, n in enumerate(names))
    )
    code = _score(
        tmp_path, scans, scans / "scio_sample.csv", fast_models, "--magnets", str(magnets)
    )
    assert code == 0
    source = TableScoreSource(tmp_path / "scores")
    assert source.names == names
    for i, name in enumerate(names):
        features = source.features(name)
        assert all(0.0 <= v <= 1.0 for v in features.shape.values())
        assert features.magnets == i % 2
    # Thick round objects cannot be held in the tongs' 30 mm jaws.
    assert source.features("beans_tin").grasps == 0


def test_score_keeps_tables_from_another_folder(
    tmp_path: Path, shared_data: Path, fast_models: Path
) -> None:
    scans = shared_data / "real_scans"
    donor = tmp_path / "donor"
    donor.mkdir()
    names = sorted(p.stem for p in scans.glob("*.ply"))
    (donor / "pierce.csv").write_text("obj,pierce\n" + "".join(f"{n}.ply,1\n" for n in names))
    spectra = scans / "scio_sample.csv"
    extra = ("--from", str(donor), "--keep", "pierce")
    assert _score(tmp_path, scans, spectra, fast_models, *extra) == 0
    assert (tmp_path / "scores" / "pierce.csv").read_text() == (donor / "pierce.csv").read_text()


def test_score_names_objects_without_a_spectrum_or_a_cloud(
    tmp_path: Path, shared_data: Path, fast_models: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scans = shared_data / "real_scans"
    clouds = tmp_path / "clouds"
    clouds.mkdir()
    for name in ("donut", "popcorn"):
        (clouds / f"{name}.ply").write_bytes((scans / f"{name}.ply").read_bytes())
    write_ply(clouds / "teapot.ply", 0.03 * np.random.default_rng(0).normal(size=(50, 3)))
    assert _score(tmp_path, clouds, scans / "scio_sample.csv", fast_models) == 2
    err = capsys.readouterr().err
    assert "no spectrum in" in err and "for teapot" in err
    assert "no cloud in" in err and "beans_tin, gelatin_box, purple_block, white_bread" in err
