"""Tests of ``toolsmith bench sim --backend ray``: same records as local, bad RAY_ADDRESS."""

from __future__ import annotations

import json
import socket
import time
from pathlib import Path

import pytest

from tests.executive.lab.test_bench_sim import _bench, _tiny_suite
from toolsmith.executive.lab.bench_sim import without_wall_clock

pytest.importorskip("ray")


@pytest.fixture(scope="module")
def tiny_suite(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _tiny_suite(tmp_path_factory.mktemp("suite") / "tiny")


def _free_port() -> int:
    """A local TCP port where nothing listens (bound, then released)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def test_the_ray_backend_gives_the_local_records(
    tiny_suite: Path,
    fast_models: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    options = ("--config", "fs+h", "--budget", "3")
    local, ray = tmp_path / "local.json", tmp_path / "ray.json"
    assert _bench(tiny_suite, fast_models, local, *options, "--backend", "local") == 0
    assert _bench(tiny_suite, fast_models, ray, *options, "--backend", "ray", "--jobs", "2") == 0
    capsys.readouterr()
    local_data, ray_data = json.loads(local.read_text()), json.loads(ray.read_text())
    assert ray_data["complete"] is True and ray_data["options"]["backend"] == "ray"
    assert [(c["config"], c["case"]) for c in ray_data["cases"]] == [
        ("fs+h", "tiny-hit-00"), ("fs+h", "tiny-hit-01")]  # fmt: skip
    assert [without_wall_clock(c) for c in ray_data["cases"]] == [
        without_wall_clock(c) for c in local_data["cases"]
    ]


def test_a_bad_ray_address_exits_2_naming_it(
    tiny_suite: Path,
    fast_models: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    address = f"127.0.0.1:{_free_port()}"
    monkeypatch.setenv("RAY_ADDRESS", address)
    started = time.perf_counter()
    assert _bench(tiny_suite, fast_models, tmp_path / "r.json", "--backend", "ray") == 2
    assert time.perf_counter() - started < 20
    err = " ".join(capsys.readouterr().err.split())
    assert f"RAY_ADDRESS='{address}'" in err
