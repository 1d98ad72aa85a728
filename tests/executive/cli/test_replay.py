"""``toolsmith replay`` on hand-written traces: the story, the tree at a tick, dot, bad traces."""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from toolsmith.executive.cli.main import build_parser
from toolsmith.executive.cli.replay import replay_command, tell_story
from toolsmith.executive.errors import TraceError
from toolsmith.executive.trace import load_trace
from toolsmith.executive.trace_tree import render_ascii, tree_at_tick

REPO_ROOT = Path(__file__).resolve().parents[3]


def node(name: str, kind: str, *children: dict[str, object], memory: bool | None = None) -> dict:
    data: dict[str, object] = {"name": name, "type": kind, "children": list(children)}
    if memory is not None:
        data["memory"] = memory
    return data


def tree(plan: dict[str, object]) -> dict[str, object]:
    return node(
        "toolsmith",
        "Parallel",
        node("Gather", "Sequence", node("PerceiveScene", "PerceiveScene")),
        node("Act", "Selector", node("IsGoalReached?", "IsGoalReached"), plan, node("Replan", "R")),
    )


def plan_subtree(n: int, pair: str) -> dict[str, object]:
    return node(
        f"Plan {n}",
        "PlanSequence",
        node(f"join-spatula {pair}", "JoinTool"),
        node(f"flip {n}", "UseTool"),
        memory=True,
    )


def tick(n: int, **changes: str) -> dict[str, object]:
    return {"event": "tick", "tick": n, "changes": changes, "t_wall": float(n)}


EVENTS: list[dict[str, object]] = [
    {"event": "start", "scenario": "cooking-flip-eggs", "seed": 3, "budget": 4, "t_wall": 0.0},
    {"event": "tree", "tick": 0, "tree": tree(plan_subtree(1, "a+b")), "t_wall": 0.01},
    tick(0, toolsmith="RUNNING", Gather="RUNNING", PerceiveScene="RUNNING", Act="RUNNING"),
    {"event": "perception", "objects": [{"name": "a"}, {"name": "b"}, {"name": "c"}], "t_wall": 1},
    {"event": "scores", "tool": "spatula", "best": 0.9, "t_wall": 1.4},
    {
        "event": "plan",
        "n": 1,
        "actions": ["(join-spatula a b)", "(flip spatula eggs)"],
        "trust": True,
        "phi": 0.9,
        "expanded": 120,
        "seconds": 0.25,
        "t_wall": 1.6,
    },
    tick(1, PerceiveScene="SUCCESS", Gather="SUCCESS", **{"Plan 1": "RUNNING"}),
    {"event": "trajectory", "skill": "join", "duration_s": 4.5, "t_wall": 2.0},
    {
        "event": "attempt",
        "n": 1,
        "action_part": "a",
        "handle": "b",
        "trust": True,
        "phi": 0.9,
        "outcome": "attach_failed",
        "measured": {"hold_force_N": 1.5, "slip_mm": 12.25},
        "t_sim": 6.5,
        "t_wall": 5.0,
    },
    tick(2, Replan="RUNNING", **{"join-spatula a+b": "FAILURE", "Plan 1": "FAILURE"}),
    {
        "event": "plan",
        "n": 2,
        "actions": ["(join-spatula c a)", "(flip spatula eggs)"],
        "trust": False,
        "phi": None,
        "expanded": 300,
        "seconds": 0.5,
        "t_wall": 5.7,
    },
    {"event": "tree", "tick": 3, "tree": tree(plan_subtree(2, "c+a")), "t_wall": 5.8},
    tick(3, Replan="SUCCESS", **{"Plan 2": "RUNNING", "join-spatula c+a": "RUNNING"}),
    {"event": "trajectory", "skill": "join", "duration_s": 4.0, "t_wall": 8.0},
    {
        "event": "attempt",
        "n": 2,
        "action_part": "c",
        "handle": "a",
        "trust": False,
        "phi": None,
        "outcome": "success",
        "measured": {"hold_force_N": 9.0},
        "t_sim": 14.0,
        "t_wall": 9.0,
    },
    tick(4, **{"join-spatula c+a": "SUCCESS", "flip 2": "RUNNING"}),
    tick(5, toolsmith="SUCCESS", Act="SUCCESS", **{"flip 2": "SUCCESS", "Plan 2": "SUCCESS"}),
    {
        "event": "summary",
        "complete": True,
        "success": True,
        "reason": "goal reached",
        "failed_attempts": 1,
        "nodes_expanded": 420,
        "wall_s": 12.0,
        "sim_s": 20.5,
        "t_wall": 12.0,
    },
]


def write_trace(path: Path, events: list[dict[str, object]], tail: str = "") -> Path:
    path.write_text("".join(json.dumps(e) + "\n" for e in events) + tail)
    return path


def replay(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = replay_command(build_parser().parse_args(["replay", *argv]))
    return code, capsys.readouterr().out


def test_the_story_tells_plans_attempts_replan_escalation_and_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "300")  # a wide terminal: no line is wrapped
    path = write_trace(tmp_path / "run.jsonl", EVENTS)
    code, out = replay([str(path)], capsys)
    assert code == 0
    expected = [
        f"trace {path}: 18 events, ticks 0 to 5",
        "scenario: cooking-flip-eggs (seed 3, budget 4)",
        "perception (t 1.00 s): objects 3: a, b, c",
        "scores (t 1.40 s): tool spatula; best 0.9",
        "plan 1 (t 1.60 s): 2 actions, trusted sensors, phi 0.900, 120 nodes expanded, 0.25 s",
        "   1. (join-spatula a b)",
        "attempt 1 (t 5.00 s, sim 6.50 s): action part a, handle b, phi 0.900, trusted sensors: "
        "ATTACH FAILED (the parts would not hold together)",
        "    measured: hold_force_N 1.5, slip_mm 12.25",
        "replan excluding 1 rejected pair: a + b",
        "ESCALATION: no trusted construction left; trust in the sensors dropped "
        "(shape score over the rejected pairs)",
        "plan 2 (t 5.70 s): 2 actions, sensors not trusted (shape only), no feature score, "
        "300 nodes expanded, 0.5 s",
        "tree: new plan subtree swapped in at tick 3",
        "attempt 2 (t 9.00 s, sim 14.00 s): action part c, handle a, no feature score, "
        "sensors not trusted (shape only): SUCCESS",
        "trajectories: join 2 (8.50 s)",
        "summary: SUCCESS (goal reached); 1 failed attempts, 420 nodes expanded, wall 12 s, "
        "sim 20.5 s",
        "tree at tick 5, structure from tick 3:",
    ]
    lines = out.splitlines()
    positions = [lines.index(line) for line in expected]
    assert positions == sorted(positions)
    assert "INCOMPLETE" not in out and "ABORTED" not in out


def statuses(text: str) -> dict[str, str]:
    """Map each drawn behaviour to its status mark."""
    return {m[1]: m[2] for m in re.finditer(r"^ *\S+ (.+) \[(.)\]$", text, re.MULTILINE)}


def test_the_tree_at_each_tick(tmp_path: Path) -> None:
    contents = load_trace(write_trace(tmp_path / "run.jsonl", EVENTS))
    at0 = statuses(render_ascii(tree_at_tick(contents, 0)))
    assert at0 == {
        "toolsmith": "*",
        "Gather": "*",
        "PerceiveScene": "*",
        "Act": "*",
        "IsGoalReached?": "-",
        "Plan 1": "-",
        "join-spatula a+b": "-",
        "flip 1": "-",
        "Replan": "-",
    }
    at2 = statuses(render_ascii(tree_at_tick(contents, 2)))
    assert (at2["Gather"], at2["Plan 1"], at2["join-spatula a+b"], at2["Replan"]) == (
        "✓",
        "✕",
        "✕",
        "*",
    )
    at3 = tree_at_tick(contents, 3)
    assert at3.tree_tick == 3
    drawn = statuses(render_ascii(at3))
    assert "Plan 1" not in drawn
    assert (drawn["Plan 2"], drawn["join-spatula c+a"], drawn["flip 2"], drawn["Replan"]) == (
        "*",
        "*",
        "-",
        "✓",
    )
    at5 = statuses(render_ascii(tree_at_tick(contents, 5)))
    assert at5["toolsmith"] == at5["flip 2"] == at5["join-spatula c+a"] == "✓"


def test_the_drawing_uses_py_trees_symbols(tmp_path: Path) -> None:
    contents = load_trace(write_trace(tmp_path / "run.jsonl", EVENTS))
    assert render_ascii(tree_at_tick(contents, 2)).splitlines()[:8] == [
        "/_/ toolsmith [*]",
        "    [-] Gather [✓]",
        "        --> PerceiveScene [✓]",
        "    [o] Act [*]",
        "        --> IsGoalReached? [-]",
        "        {-} Plan 1 [✕]",
        "            --> join-spatula a+b [✕]",
        "            --> flip 1 [-]",
    ]


def test_tick_prints_only_that_tree(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_trace(tmp_path / "run.jsonl", EVENTS)
    code, out = replay([str(path), "--tick", "1"], capsys)
    assert code == 0
    assert out.splitlines()[0] == "tree at tick 1, structure from tick 0:"
    assert "        {-} Plan 1 [*]" in out.splitlines()
    assert "scenario" not in out


def test_dot_draws_the_tree_at_a_tick(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_trace(tmp_path / "run.jsonl", EVENTS)
    code, out = replay([str(path), "--tick", "2", "--dot"], capsys)
    assert code == 0
    assert out.startswith('digraph "tick 2" {\n') and out.endswith("}\n")
    assert (
        '  "Plan 1" [label="Plan 1\\n[✕] FAILURE", shape=box, fillcolor=orange, color=red];'
    ) in out
    assert '  "Act" -> "Plan 1";' in out
    assert out.count(" -> ") == 8
    _, last = replay([str(path), "--dot"], capsys)
    assert '"Plan 2" [label="Plan 2\\n[✓] SUCCESS"' in last


def test_a_tick_outside_the_trace_is_bad_input(tmp_path: Path) -> None:
    path = write_trace(tmp_path / "run.jsonl", EVENTS)
    args = argparse.Namespace(trace=str(path), tick=9, dot=False)
    with pytest.raises(TraceError, match=r"--tick 9: the trace has ticks 0 to 5"):
        replay_command(args)


def test_a_truncated_trace_is_told_as_incomplete(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "300")  # a wide terminal: no line is wrapped
    path = write_trace(tmp_path / "run.jsonl", EVENTS[:9], tail='{"event": "tick", "tick": 2, ')
    code, out = replay([str(path)], capsys)
    assert code == 0
    assert "attempt 1 (t 5.00 s, sim 6.50 s): action part a, handle b" in out
    assert (
        "INCOMPLETE: the trace ends without a summary (the run crashed, was killed or is still "
        "running)"
    ) in out
    assert (
        "INCOMPLETE: line 10 was cut short (skipped); the run was interrupted while writing" in out
    )
    assert "tree at tick 1, structure from tick 0:" in out


def test_crashed_and_aborted_runs_are_marked(tmp_path: Path) -> None:
    crashed = {"event": "summary", "complete": False, "error": "RuntimeError: boom"}
    story = tell_story(load_trace(write_trace(tmp_path / "a.jsonl", [*EVENTS[:3], crashed])))
    assert story[-2:] == [
        "summary: no result",
        "INCOMPLETE: the run stopped early: RuntimeError: boom",
    ]
    aborted = {"event": "summary", "success": False, "reason": "aborted by the operator"}
    story = tell_story(load_trace(write_trace(tmp_path / "b.jsonl", [aborted])))
    assert story[1] == "scenario: not recorded (the trace has no start event)"
    assert story[-1] == "ABORTED: the run was stopped before it finished"


def test_a_vetoed_attempt_and_no_plan(tmp_path: Path) -> None:
    vetoed = {**EVENTS[8], "outcome": "vetoed", "measured": {}}
    empty = {"event": "plan", "n": 2, "actions": None, "trust": True, "expanded": 7}
    story = tell_story(load_trace(write_trace(tmp_path / "v.jsonl", [vetoed, empty])))
    assert story[2].endswith("trusted sensors: VETOED by the operator")
    assert story[3] == "replan excluding 1 rejected pair: a + b"
    assert story[4].startswith("plan 2 (t ?): NO PLAN found, trusted sensors, no feature score")


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (tick(1, Act="DONE"), r"run\.jsonl:3: changes\.Act: expected one of RUNNING, SUCCESS"),
        ({"event": "tick", "tick": "1", "changes": {}}, r"run\.jsonl:3: tick: expected a whole"),
        (
            {"event": "tree", "tick": 1, "tree": node("x", "Sequence", node("x", "A"))},
            r"run\.jsonl:3: tree: behaviour name 'x' is used twice",
        ),
        (
            {"event": "tree", "tick": 1, "tree": node("x", "Sequence", {"name": "y"})},
            r"run\.jsonl:3: tree\.children\[0\]\.type: expected a string, got None",
        ),
    ],
)
def test_a_malformed_tree_or_tick_names_file_and_line(
    tmp_path: Path, bad: dict[str, object], message: str
) -> None:
    path = write_trace(tmp_path / "run.jsonl", [*EVENTS[1:3], bad])
    with pytest.raises(TraceError, match=message):
        tree_at_tick(load_trace(path), 1)


def test_a_trace_without_a_tree_has_a_story_but_no_drawing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_trace(tmp_path / "run.jsonl", [EVENTS[0]])
    code, out = replay([str(path)], capsys)
    assert code == 0 and "tree at tick" not in out
    with pytest.raises(TraceError, match=r"run\.jsonl: the trace records no tree"):
        replay_command(argparse.Namespace(trace=str(path), tick=None, dot=True))


def test_replay_imports_neither_py_trees_nor_pybullet() -> None:
    code = (
        "import sys, toolsmith.executive.cli.replay; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'py_trees', 'pybullet'}))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True, text=True, check=True
    )
    assert done.stdout.strip() == "[]"


PERCEPTION_AND_SCORES: list[dict[str, object]] = [
    {"event": "start", "scenario": "woodworking-hit-nail", "seed": 3, "t_wall": 0.0},
    {
        "event": "perception", "stage": "segmentation", "unmatched_objects": [],
        "unnamed_clusters": 1, "t_wall": 0.83,
        "objects": {
            f"object_{i}": {"points": 800 + i, "centroid_m": [0.3364, 0.2551, 0.6413],
                            "extents_m": [0.0805, 0.0804, 0.0737]}
            for i in range(14)
        },
    },
    {
        "event": "scores", "stage": "objects", "t_wall": 1.13,
        "objects": {
            "purple_block": {
                "seen": True, "handle": 0.0016355796251446009, "pierceable": False,
                "shape": {"hit": 0.27751508355140686, "squeegee": 0.44209614396095276},
                "material": {"hit": 0.9931173045859225, "screw": "-inf"},
            },
        },
    },
    {
        "event": "scores", "stage": "candidates", "candidates": 6, "rejected": 6, "t_wall": 1.2,
        "top": [
            {"tool": "hit", "action_part": "purple_block", "handle": "screwdriver_small",
             "phi": "-inf", "shape": 0.16439458014730057},
        ],
    },
]  # fmt: skip


def test_perception_and_scores_are_short_tables(tmp_path: Path) -> None:
    story = tell_story(load_trace(write_trace(tmp_path / "run.jsonl", PERCEPTION_AND_SCORES)))
    assert max(len(line) for line in story) < 100
    start = story.index("perception (t 0.83 s): stage segmentation; unmatched_objects none; "
                        "unnamed_clusters 1")  # fmt: skip
    assert story[start + 1].split() == ["objects", "points", "centroid_m", "extents_m"]
    assert story[start + 2].split() == [
        "object_0", "800", "0.336,", "0.255,", "0.641", "0.0805,", "0.0804,", "0.0737",
    ]  # fmt: skip
    assert story[start + 14] == "  … (+2 more)"
    row = next(line for line in story if line.strip().startswith("purple_block  yes"))
    assert row.split() == ["purple_block", "yes", "0.00164", "no", "squeegee", "0.4421", "hit",
                           "0.9931"]  # fmt: skip
    assert "scores (t 1.20 s): stage candidates; candidates 6; rejected 6" in story
    top = next(line for line in story if "screwdriver_small" in line)
    assert top.split() == ["1", "hit", "purple_block", "screwdriver_small", "-inf", "0.164"]


def test_at_80_columns_every_line_fits_and_no_table_cell_is_lost(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write_trace(tmp_path / "run.jsonl", [*PERCEPTION_AND_SCORES, *EVENTS])
    wide = tell_story(load_trace(path))
    monkeypatch.setenv("COLUMNS", "80")
    code, out = replay([str(path)], capsys)
    assert code == 0
    assert max(len(line) for line in out.splitlines()) <= 80
    assert max(len(line) for line in wide) > 80  # the story needed fitting
    words = set(out.split())
    assert {w for line in wide for w in line.split()} <= words
    monkeypatch.setenv("COLUMNS", "300")
    assert replay([str(path)], capsys)[1].splitlines()[: len(wide)] == wide
