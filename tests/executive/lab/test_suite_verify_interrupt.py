"""An interrupted ``suite verify`` keeps the report of the scenes it verified."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from test_suite_build import TINY, TINY_SEED, every_pair, fake_physics

from toolsmith.executive.lab.suite_build import BuildConfig, build_suite
from toolsmith.executive.lab.suite_verify import VerifyEvent, reverify_suite


def test_a_ctrl_c_in_the_second_scene_leaves_the_first_saved(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fake = fake_physics(monkeypatch, every_pair)  # the saving is under test, not the physics
    folder = tmp_path / "suite"
    build_suite(BuildConfig(TINY, TINY.tools, 2, seed=TINY_SEED, out=folder))
    first, second = "tiny-sim-hit-00", "tiny-sim-hit-01"
    saved: list[dict[str, object]] = []
    fake.calls.clear()

    def on_event(event: VerifyEvent) -> None:
        if event.scene == second:
            raise KeyboardInterrupt  # as Ctrl-C, or SIGTERM through StopSignals, would

    with pytest.raises(KeyboardInterrupt):
        reverify_suite(folder, on_event=on_event, save=saved.append)
    assert len(saved) == 1
    assert saved[0]["complete"] is False
    assert [s["scenario"] for s in saved[0]["scenes"]] == [first]  # type: ignore[attr-defined]
    stored = json.loads((folder / f"{first}.verification.json").read_text(encoding="utf-8"))
    trials = sum(len(p["trials"]) for p in stored["pairs"])
    assert len(fake.calls) == trials + 1  # the first scene's trials, then the second's first
    report = reverify_suite(folder)
    assert report["complete"] is True and report["kept"] == 2 and report["changed_pairs"] == 0
    assert [s["scenario"] for s in report["scenes"]] == [first, second]
