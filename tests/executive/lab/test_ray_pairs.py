"""Tests of ``suite build --backend ray``: pairs verified as Ray tasks from shipped bytes."""

from __future__ import annotations

import dataclasses
import json
import math
import signal
import sys
from pathlib import Path
from typing import Any

import pytest

from toolsmith.executive.cli.main import main
from toolsmith.executive.lab.ray_pairs import RayPairPool, ray_pair_pool
from toolsmith.executive.lab.scene_verification import (
    PairOutcome,
    PairTruth,
    verify_pair,
    verify_scene,
)
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.scenario import PlacedObject, Scenario, load_scenario
from toolsmith.worlds.suites import COPIES, perturbed_copy, scenario_json

ray = pytest.importorskip("ray")

HIT = load_scenario("woodworking-hit-nail")

FOUR = {"metal_square": (0.5, 0.24), "wood_long_endPoint": (0.5, 0.42),
        "yellow_foam": (0.32, 0.08), "screwdriver_small": (0.55, 0.06)}  # fmt: skip
"""A hit scene of four parts: three attachable pairs, metal_square on wood_long_endPoint works."""


def tiny_hit_scene(objects: dict[str, tuple[float, float]] | None = None) -> Scenario:
    """The hit-nail task with ``objects`` (name -> x, y; default :data:`FOUR`), no answer."""
    placed = tuple(
        PlacedObject(name, Pose.from_xyz_yaw(x, y, 0.6, math.radians(0.0)))
        for name, (x, y) in (objects or FOUR).items()
    )
    return Scenario("tiny-hit", HIT.domain, HIT.task, placed, HIT.props, HIT.seed)


def tiny_hit_file(folder: Path) -> tuple[Scenario, Path]:
    """The four-part hit scene, written to ``folder`` as one file."""
    scene = tiny_hit_scene()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "tiny-hit.json"
    path.write_text(json.dumps(scenario_json(scene)), encoding="utf-8")
    return scene, path


def tiny_hit_copies(
    folder: Path, objects: dict[str, tuple[float, float]] | None = None
) -> tuple[Scenario, list[Path]]:
    """A tiny hit scene and its :data:`COPIES` perturbed copies, written to ``folder``."""
    scene = tiny_hit_scene(objects)
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for k in range(COPIES):
        files.append(folder / f"tiny-hit.copy{k}.json")
        files[-1].write_text(json.dumps(scenario_json(perturbed_copy(scene, k))), encoding="utf-8")
    return scene, files


def without_seconds(pair: PairTruth) -> PairTruth:
    """The pair's record without its trials' wall-clock times."""
    return dataclasses.replace(pair, trials=tuple(without_time(t) for t in pair.trials))


def without_time(outcome: PairOutcome) -> PairOutcome:
    """The outcome without its wall-clock time."""
    return dataclasses.replace(outcome, seconds=0.0)


def test_the_ray_pair_pool_gives_the_local_verification(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    two = {name: FOUR[name] for name in ("metal_square", "wood_long_endPoint")}
    scene, files = tiny_hit_copies(tmp_path, two)
    local = verify_scene(scene, files)
    with ray_pair_pool(2) as pool:
        assert isinstance(pool, RayPairPool)
        shipped = verify_scene(scene, files, pool)
        assert len(shipped.pairs) == 2
        # Each trial keeps its copy (the task is told which copy its bytes are).
        assert [[t.copy for t in p.trials] for p in shipped.pairs] == [[0, 1, 2], [0, 1, 2]]
        # A pair task reads the bytes put at submission, not the driver's file.
        late = pool.submit(verify_pair, str(files[2]), "metal_square", "wood_long_endPoint",
                           "hit", copy=2)  # fmt: skip
        files[2].unlink()
        works = next(p for p in shipped.pairs if p.construction.action_part == "metal_square")
        assert without_time(late.result()) == without_time(works.trials[2])
    assert not ray.is_initialized()
    assert shipped.accepted and shipped.reason == local.reason
    assert [without_seconds(p) for p in shipped.pairs] == [without_seconds(p) for p in local.pairs]


def test_cancelling_a_pair_cancels_its_ray_task_and_an_abort_cancels_the_rest(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    # Python's own Ctrl-C handler, whatever an earlier test in this process left installed.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    _, file = tiny_hit_file(tmp_path)
    pair = (str(file), "yellow_foam", "screwdriver_small", "hit")
    try:
        waiting, running = _cancel_and_interrupt(file, pair)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert waiting.cancelled() and (running.cancelled() or running.done())
    assert not ray.is_initialized()


def _cancel_and_interrupt(file: Path, pair: tuple[str, str, str, str]) -> tuple[Any, Any]:
    """Cancel a queued pair, then Ctrl-C while two run; return (waiting, running)."""
    with pytest.raises(KeyboardInterrupt), ray_pair_pool(1) as pool:
        first = pool.submit(verify_pair, str(file), "metal_square", "wood_long_endPoint", "hit")
        queued = pool.submit(verify_pair, *pair)
        assert queued.cancel()  # one CPU: still waiting behind the first
        with pytest.raises(ray.exceptions.TaskCancelledError):
            ray.get(queued.ref)  # type: ignore[attr-defined]
        assert queued.cancelled()
        assert first.result().outcome == "success"
        with pytest.raises(TypeError, match="verify_pair only"):
            pool.submit(print, str(file))  # type: ignore[arg-type]
        running, waiting = pool.submit(verify_pair, *pair), pool.submit(verify_pair, *pair)
        signal.raise_signal(signal.SIGINT)  # Ctrl-C while they run
    return waiting, running


def test_suite_build_backend_ray_without_ray_is_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails
    code = main(["suite", "build", "--tools", "hit", "--per-tool", "1", "--backend", "ray",
                 "--out", str(tmp_path / "o")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2
    assert "--backend ray needs ray, an optional extra: pip install 'toolsmith[ray]'" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()
