"""``toolsmith scenarios``, ``snapshot`` and ``try`` on the built-in scenarios."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from toolsmith.executive.cli.main import main
from toolsmith.worlds.scenario import DEFAULT_SCENARIO


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_scenarios_lists_the_builtins_and_marks_the_default(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out, err = run(["scenarios"], capsys)
    assert code == 0, err
    assert re.search(rf"^\* {DEFAULT_SCENARIO}\s+cooking\s+flip\s+10$", out, re.MULTILINE)
    assert re.search(r"^  woodworking-hit-nail\s+woodworking\s+hit\s+8$", out, re.MULTILINE)
    assert out.splitlines()[-1] == "* the default scenario"


def test_snapshot_writes_a_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_file = tmp_path / "eggs.png"
    code, out, err = run(["snapshot", DEFAULT_SCENARIO, "--out", str(out_file)], capsys)
    assert code == 0, err
    assert out_file.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.startswith(f"wrote {out_file}")


def test_snapshot_into_a_missing_folder_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(
        ["snapshot", DEFAULT_SCENARIO, "--out", str(tmp_path / "no/x.png")], capsys
    )
    assert code == 2 and out == ""
    assert err.startswith("toolsmith: error: --out:") and "no such folder" in err


def test_try_the_intended_spatula_works(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["try", DEFAULT_SCENARIO, "metal_square", "tongs"], capsys)
    assert code == 0, out + err
    lines = out.splitlines()
    assert lines[0].startswith("join: ok (grasp, strength 16.8 N): tongs's jaws clamp metal_square")
    assert lines[1].startswith("use flip: pancake_normal_z -0.9") and lines[1].endswith("success")
    assert lines[2].startswith("time: ")


def test_try_a_part_too_small_for_the_jaws_exits_one(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["try", DEFAULT_SCENARIO, "coin", "tongs"], capsys)
    assert code == 1, err
    assert out.splitlines()[0] == (
        "join: failed (grasp with tongs): coin is too small for the jaws "
        "(covers 12 mm of their 50 mm)"
    )


@pytest.mark.parametrize(
    ("argv", "pattern"),
    [
        (
            ["try", DEFAULT_SCENARIO, "hammer", "tongs"],
            r"ACTION_PART: 'hammer' is not an object of cooking-flip-eggs \(objects: beans_tin, ",
        ),
        (
            ["try", DEFAULT_SCENARIO, "metal_square", "spoon"],
            r"HANDLE: 'spoon' is not an object of cooking-flip-eggs \(objects: .*yellow_foam\)",
        ),
        (
            ["try", DEFAULT_SCENARIO, "tongs", "tongs"],
            r"ACTION_PART and HANDLE are both 'tongs'",
        ),
        (
            ["try", "cooking-fry-bacon", "metal_square", "tongs"],
            r"unknown scenario 'cooking-fry-bacon' \(built-in: cleaning-rake-blocks, ",
        ),
    ],
)
def test_try_bad_input_exits_two(
    argv: list[str], pattern: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(argv, capsys)
    assert code == 2
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("toolsmith: error: ")
    assert re.search(pattern, lines[0]), lines[0]
