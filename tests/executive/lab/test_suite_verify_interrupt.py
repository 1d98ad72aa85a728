"""An interrupted ``suite verify`` keeps the report of the scenes it verified."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from test_suite_verify import _suite

from toolsmith.executive.lab.suite_verify import VerifyEvent, reverify_suite


def _two_scenes(folder: Path) -> Path:
    """The one-scene suite of ``test_suite_verify`` with a copy of its scene as a second."""
    _suite(folder)
    for suffix in (".json", ".verification.json"):
        shutil.copy(folder / f"tiny-00{suffix}", folder / f"tiny-01{suffix}")
    manifest = json.loads((folder / "manifest.json").read_text())
    second = {**manifest["scenes"][0], "scenario": "tiny-01", "file": "tiny-01.json",
              "verification": "tiny-01.verification.json"}  # fmt: skip
    manifest["scenes"].append(second)
    (folder / "manifest.json").write_text(json.dumps(manifest))
    return folder


def test_a_ctrl_c_in_the_second_scene_leaves_the_first_saved(tmp_path: Path) -> None:
    folder = _two_scenes(tmp_path / "suite")
    saved: list[dict[str, object]] = []

    def on_event(event: VerifyEvent) -> None:
        if event.scene == "tiny-01":
            raise KeyboardInterrupt  # as Ctrl-C, or SIGTERM through StopSignals, would

    with pytest.raises(KeyboardInterrupt):
        reverify_suite(folder, on_event=on_event, save=saved.append)
    assert len(saved) == 1
    assert saved[0]["complete"] is False
    assert [s["scenario"] for s in saved[0]["scenes"]] == ["tiny-00"]  # type: ignore[attr-defined]
    report = reverify_suite(folder)
    assert report["complete"] is True and report["kept"] == 2
