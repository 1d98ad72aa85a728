"""Tests of the Ray backend's shipping of files as bytes, and of a stop during a Ray sweep."""

from __future__ import annotations

import json
import signal
from pathlib import Path
from typing import Any

import pytest

from tests.executive.lab.test_bench_sim import _bench, _tiny_suite
from toolsmith.executive.lab.ray_backend import materialise, model_files, shipped
from toolsmith.executive.live_scores import load_components
from toolsmith.perception.model_folder import read_model_folder


def test_the_shipped_models_load_from_a_folder_of_their_own(
    fast_models: Path, tmp_path: Path
) -> None:
    models = model_files(fast_models)
    found = read_model_folder(fast_models)
    assert set(models.files) == {"manifest.json", found.shape_file.name, found.material_file.name}
    assert models.files["manifest.json"] == (fast_models / "manifest.json").read_bytes()
    materialise(tmp_path / "copy", models.files)
    load_components(tmp_path / "copy")  # raises when a file the loader reads is missing
    assert model_files(tmp_path / "copy") == models


def test_the_digest_changes_with_a_name_or_a_byte() -> None:
    base = shipped({"a": b"1", "b": b"2"})
    assert shipped({"b": b"2", "a": b"1"}).digest == base.digest
    assert shipped({"a": b"1", "b": b"3"}).digest != base.digest
    assert shipped({"a": b"1", "c": b"2"}).digest != base.digest


@pytest.mark.parametrize("name", ["/etc/x", "../x", "a/../../x", ""])
def test_materialise_refuses_a_name_outside_the_folder(name: str, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="expected a relative name inside the folder"):
        materialise(tmp_path, {name: b"x"})
    assert not any(tmp_path.iterdir())


def test_sigterm_during_a_ray_sweep_cancels_the_tasks_and_shuts_ray_down(
    fast_models: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    ray = pytest.importorskip("ray")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    cancelled: list[tuple[Any, bool]] = []
    real_cancel, real_wait = ray.cancel, ray.wait

    def recording_cancel(ref: Any, force: bool = False) -> None:
        cancelled.append((ref, force))
        real_cancel(ref, force=force)

    def wait_then_sigterm(*args: Any, **kwargs: Any) -> Any:
        signal.raise_signal(signal.SIGTERM)  # arrives while the cases run
        return real_wait(*args, **kwargs)

    monkeypatch.setattr(ray, "cancel", recording_cancel)
    monkeypatch.setattr(ray, "wait", wait_then_sigterm)
    suite, out = _tiny_suite(tmp_path / "tiny"), tmp_path / "r.json"
    code = _bench(suite, fast_models, out, "--config", "fs+h", "--backend", "ray")
    assert code == 143
    assert "stopped by SIGTERM" in capsys.readouterr().err
    assert len(cancelled) == 2 and all(force for _, force in cancelled)
    assert not ray.is_initialized()
    assert not out.exists() or json.loads(out.read_text())["complete"] is False
