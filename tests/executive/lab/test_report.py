from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from toolsmith.executive.cli.main import main
from toolsmith.executive.lab.report import PLOTS, ReportError, load_results, success_by_budget

ROOT = Path(__file__).resolve().parents[3]
REAL = ROOT / "benchmarks" / "results" / "real_12_sets_all_configs.json"


def _case(tool: str, config: str, success: bool, failed: int, nodes: int, **extra: Any) -> dict:
    domain = {"flip": "cooking", "hit": "assembly"}[tool]
    return {
        "tool": tool,
        "domain": domain,
        "case": f"{tool}_00",
        "config": config,
        "success": success,
        "trusted_success": False,
        "failed_attempts": failed,
        "status": "success" if success else "exhausted",
        "nodes_expanded": nodes,
        "plan_length": 5,
        "search_seconds": 0.5,
        "attempts": [],
        **extra,
    } | (_sim(tool, extra) if set(extra) & SIM_FIELDS else {})


SIM_FIELDS = {"wall_s", "sim_s", "tool_built", "first_tool", "task"}


def _sim(tool: str, extra: dict[str, Any]) -> dict[str, Any]:
    """The fields bench sim adds, defaulted where a test does not set them."""
    sim = {"seed": 0, "truth": None, "reason": "", "wall_s": 0.0, "sim_s": 0.0}
    sim |= {"phases_wall_s": {}, "tool_built": None, "first_tool": None, "task": tool}
    return sim | extra


CASES = [
    _case("flip", "fs+h", True, 0, 10, trusted_success=True),
    _case("flip", "fs+h", True, 2, 30, trusted_success=False),
    _case("hit", "fs+h", False, 3, 0, trusted_success=False),
    _case("flip", "h", True, 1, 100, trusted_success=True),
]


def _write(tmp_path: Path, data: object, name: str = "results.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def _report(tmp_path: Path, data: object) -> str:
    out = tmp_path / "docs" / "results.md"
    assert main(["report", str(_write(tmp_path, data)), "--out", str(out)]) == 0
    return out.read_text(encoding="utf-8")


def test_table1_cells(tmp_path: Path) -> None:
    text = _report(tmp_path, {"created": "today", "cases": CASES})
    assert "| domain / tool | fs+h failed | fs+h nodes | h failed | h nodes |" in text
    assert "| assembly / hit | 3.00 | 0 | - | - |" in text
    assert "| cooking / flip | 1.00 | 20 | 1.00 | 100 |" in text
    assert "| **all** | 1.67 | 13 | 1.00 | 100 |" in text
    assert "Table 2" not in text
    assert "- created: `today`" in text


def test_overall_and_trust_tables(tmp_path: Path) -> None:
    text = _report(tmp_path, {"cases": CASES})
    assert "| fs+h | 2/3 | 1.67 | 13 | 0.500 |" in text
    # h plans without the feature score: no trust to drop, so no trusted column.
    assert "| flip | 1/2 | 2/2 | - | 1/1 |" in text
    assert "| hit | 0/1 | 0/1 | - | - |" in text
    assert "| **all** | 1/3 | 2/3 | - | 1/1 |" in text


def test_success_against_budget(tmp_path: Path) -> None:
    cases = load_results(_write(tmp_path, {"cases": CASES})).cases
    assert success_by_budget(cases, "fs+h") == pytest.approx([1 / 3, 1 / 3, 2 / 3, 2 / 3])
    assert success_by_budget(cases, "h") == [0.0, 1.0, 1.0, 1.0]
    text = _report(tmp_path, {"cases": CASES})
    assert "| budget k | fs+h | h |" in text
    assert "| 0 | 33.3% | 0.0% |" in text
    assert "| 2 | 66.7% | 100.0% |" in text
    assert "| 3 | 66.7% | 100.0% |" in text


def test_table2_sim_fields_and_adaptability(tmp_path: Path) -> None:
    cases = [
        _case("flip", "fs+h", True, 1, 10, wall_s=2.0, sim_s=4.0, tool_built="flip", task="cook"),
        _case(
            "flip", "wastar+ff", True, 3, 50, wall_s=1.0, sim_s=2.0, tool_built="scoop", task="cook"
        ),
    ]
    text = _report(tmp_path, {"cases": cases})
    assert "## Table 2" in text
    assert "| cooking / flip | 1.00 | 10 | 3.00 | 50 |" in text
    assert "| config | success | failed attempts | nodes | search s | wall s | sim s |" in text
    assert "| wastar+ff | 1/1 | 3.00 | 50 | 0.500 | 1.000 | 2.000 |" in text
    assert "| fs+h | 1/1 | 100.0% |" in text
    assert "| wastar+ff | 0/1 | 0.0% |" in text
    assert "| flip | 0/1 | 1/1 | 0/1 | 1/1 |" in text  # Table 3: no trusted success


def test_plots_written_and_linked(tmp_path: Path) -> None:
    text = _report(tmp_path, {"cases": CASES})
    links = re.findall(r"!\[[^\]]+\]\(([^)]+)\)", text)
    assert links == [
        "results_failed_attempts.png",
        "results_success_budget.png",
        "results_nodes_expanded.png",
    ]
    for name in links:
        png = tmp_path / "docs" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert png.stat().st_size > 1000


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, r"results\.json: cannot read results file"),
        ("{not json", r"results\.json:1:2: not valid JSON"),
        ([1, 2], r"results\.json: expected an object with a list 'cases'"),
        ({"cases": []}, r"results\.json: no cases to report"),
        (
            {"cases": [CASES[0], {k: v for k, v in CASES[1].items() if k != "failed_attempts"}]},
            r"results\.json: cases\[1\]: missing field 'failed_attempts'",
        ),
        (
            {"cases": [{**CASES[0], "nodes_expanded": "many"}]},
            r"results\.json: cases\[0\]: field 'nodes_expanded': expected int, got 'many'",
        ),
        (
            {"cases": [{**CASES[0], "success": 1}]},
            r"results\.json: cases\[0\]: field 'success': expected bool, got 1",
        ),
    ],
)
def test_bad_results_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: object, message: str
) -> None:
    path = tmp_path / "results.json"
    if isinstance(content, str):
        path.write_text(content, encoding="utf-8")
    elif content is not None:
        _write(tmp_path, content)
    with pytest.raises(ReportError, match=message):
        load_results(path)
    assert main(["report", str(path), "--out", str(tmp_path / "r.md")]) == 2
    err = capsys.readouterr().err
    assert re.search("toolsmith: error: .*" + message, err)
    assert not (tmp_path / "r.md").exists()


def test_real_results_fs_h_mean(tmp_path: Path) -> None:
    cases = json.loads(REAL.read_text(encoding="utf-8"))["cases"]
    fs_h = [c["failed_attempts"] for c in cases if c["config"] == "fs+h"]
    out = tmp_path / "results.md"
    assert main(["report", str(REAL), "--out", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    all_row = next(line for line in text.splitlines() if line.startswith("| **all** | "))
    assert all_row.split(" | ")[1] == f"{sum(fs_h) / len(fs_h):.2f}"
    assert f"| fs+h | 12/12 | {sum(fs_h) / len(fs_h):.2f} |" in text


def test_help_imports_no_matplotlib() -> None:
    code = (
        "import sys\nfrom toolsmith.executive.cli.main import main\n"
        "try:\n    main(['report', '--help'])\nexcept SystemExit:\n    pass\n"
        "print(sorted(n for n in sys.modules if n.startswith(('matplotlib', 'numpy'))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert "toolsmith report benchmarks/results/" in out.stdout
    assert out.stdout.strip().endswith("[]")


def _suites(tmp_path: Path) -> list[Path]:
    """Write a paper-sim, a faults-sim and an adapt-sim results file (adapt-sim by its stem)."""
    paper = {"options": {"suite": "paper-sim"}, "cases": CASES}
    faults = {"options": {"suite": "faults-sim"}, "cases": CASES[:3]}
    adapt = [
        _case("flip", "fs+h", True, 0, 10, tool_built="flip", first_tool="flip", task="cook"),
        _case("flip", "fs+h", True, 1, 20, tool_built="flip", first_tool="hit", task="cook"),
        _case("hit", "fs+h", False, 2, 30, tool_built="flip", first_tool="flip", task="cook"),
    ]
    return [
        _write(tmp_path, paper, "sim_paper.json"),
        _write(tmp_path, faults, "sim_faults.json"),
        _write(tmp_path, {"cases": adapt}, "adapt-sim.json"),
    ]


def test_several_files_one_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "docs" / "results.md"
    assert main(["report", *map(str, _suites(tmp_path)), "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    text = out.read_text(encoding="utf-8")
    headings = [line for line in text.splitlines() if line.startswith("## ")]
    assert headings == ["## Headline", "## paper-sim", "## faults-sim", "## adapt-sim"]
    # Two scenes of fs+h (flip 0 and 2 failed, hit 3): resampled, 1.00 to 3.00.
    assert (
        "- **paper-sim** (4 cases): fs+h 2/3, 1.67 [1.00, 3.00] failed; "
        "h 1/1, 1.00 [1.00, 1.00] failed"
    ) in text
    assert "- **faults-sim** (3 cases): fs+h 2/3, 1.67 [1.00, 3.00] failed" in text
    assert (
        "- **adapt-sim** (3 cases): fs+h 2/3, 1.00 [0.50, 2.00] failed, right tool built 2/3, "
        "right first tool 1/3"
    ) in text
    assert text.count("### Overall") == 3
    assert text.count("### Table 3") == 3  # trusted_success is in every case record
    assert "| config | right tool | right first tool | accuracy |" in text
    assert "| fs+h | 2/3 | 1/3 | 66.7% |" in text
    assert text.count("Paper (real objects): ") == 2
    paper = text.index("## paper-sim")
    budget = text.index("Paper (real objects): FS+H: about 2.3 failed attempts on average")
    assert paper < text.index("### Success against the budget", paper) < budget
    assert budget < text.index("## faults-sim")
    assert "86.67% success within a budget of 8 failed attempts; 100% only within 39" in text
    assert text.index("Paper (real objects): adaptability: 27/30 right tool") > text.index(
        "### Adaptability", text.index("## adapt-sim")
    )
    links = re.findall(r"!\[[^\]]+\]\(([^)]+)\)", text)
    assert len(links) == len(set(links)) == 9
    assert links[:3] == [f"results_paper-sim_{name}.png" for name in PLOTS]
    assert links[6:] == [f"results_adapt-sim_{name}.png" for name in PLOTS]
    for name in links:
        assert (tmp_path / "docs" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_adaptability_without_first_tool(tmp_path: Path) -> None:
    cases = [_case("flip", "fs+h", True, 0, 10, tool_built="flip", task="cook")]
    text = _report(tmp_path, {"cases": cases})
    assert "| config | right tool | accuracy |" in text
    assert "right first tool" not in text and "Paper" not in text


def test_bad_second_file_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good, _, _ = _suites(tmp_path)
    bad = _write(tmp_path, {"cases": [{**CASES[0], "success": "yes"}]}, "bad.json")
    out = tmp_path / "docs" / "results.md"
    assert main(["report", str(good), str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "bad.json: cases[0]: field 'success': expected bool, got 'yes'" in err
    assert not (tmp_path / "docs").exists()


def test_same_suite_twice_gets_numbered(tmp_path: Path) -> None:
    paper = _suites(tmp_path)[0]
    out = tmp_path / "r.md"
    assert main(["report", str(paper), str(paper), "--out", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    assert "## paper-sim-2" in text and "- **paper-sim-2** (4 cases)" in text
    assert (tmp_path / "r_paper-sim-2_nodes_expanded.png").exists()


def test_adaptability_counts_a_case_that_built_nothing_as_wrong() -> None:
    from toolsmith.executive.lab.report import adapt_counts, parse_case

    cases = [
        parse_case(_case("hit", "fs+h", True, 0, 10, tool_built="hit", first_tool="hit"), "a"),
        parse_case(_case("hit", "fs+h", False, 10, 90, tool_built=None, first_tool="flip"), "b"),
    ]
    assert adapt_counts(cases) == (1, 1, 2)


def test_no_adaptability_table_when_every_task_has_one_tool() -> None:
    from toolsmith.executive.lab.report import adaptability_table, parse_case

    cases = [parse_case(_case("hit", "fs+h", True, 0, 10, tool_built="hit", task="hit"), "a")]
    assert adaptability_table(cases, ["fs+h"]) is None
    adapt = [parse_case(_case("hit", "fs+h", True, 0, 10, tool_built="hit", task="fasten"), "a")]
    assert adaptability_table(adapt, ["fs+h"]) is not None


def test_a_trusted_only_run_is_titled_apart_from_the_escalated_one(tmp_path: Path) -> None:
    faults = _suites(tmp_path)[1]
    trusted = {"options": {"suite": "faults-sim", "escalate": False}, "cases": CASES[:3]}
    out = tmp_path / "r.md"
    trusted_file = _write(tmp_path, trusted, "sim_faults_trusted.json")
    assert main(["report", str(faults), str(trusted_file), "--out", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    headings = [line for line in text.splitlines() if line.startswith("## ")]
    assert headings == ["## Headline", "## faults-sim", "## faults-sim-no-escalate"]
    assert (tmp_path / "r_faults-sim-no-escalate_nodes_expanded.png").exists()


def test_a_results_file_with_a_bad_byte_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = json.dumps({"cases": CASES}).encode()
    at = text.index(b'"cases"') + 2
    path = tmp_path / "results.json"
    path.write_bytes(text[:at] + b"\xfe" + text[at:])
    message = f"{path}: not UTF-8 text: byte 0xfe at byte offset {at}"
    with pytest.raises(ReportError, match=re.escape(message)):
        load_results(path)
    assert main(["report", str(path), "--out", str(tmp_path / "r.md")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert not (tmp_path / "r.md").exists()


def test_a_results_file_with_a_byte_order_mark_is_read(tmp_path: Path) -> None:
    path = tmp_path / "results.json"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps({"cases": CASES}).encode())
    assert len(load_results(path).cases) == len(CASES)


def test_an_open_world_adapt_case_is_right_when_it_built_a_tool_that_works_there() -> None:
    from toolsmith.executive.lab.report import adapt_counts, adaptability_table
    from toolsmith.planner.case_record import CaseRecord, SimCase, TaskChoice

    def case(built: str, first: str, right: tuple[str, ...]) -> CaseRecord:
        choice = TaskChoice(first, "fasten", right)
        sim = SimCase(1, None, "done", 1.0, 1.0, {}, built, choice)
        return CaseRecord(tool="fasten", domain="woodworking", case=f"a-{built}-{first}",
                          config="fs+h", success=True, trusted_success=True, failed_attempts=0,
                          status="success", nodes_expanded=1, plan_length=2,
                          search_seconds=0.0, attempts=(), sim=sim)  # fmt: skip

    cases = [case("screw", "screw", ("hit", "screw")), case("hit", "screw", ("hit",)),
             case("screw", "screw", ("hit",))]  # fmt: skip
    assert adapt_counts(cases) == (2, 1, 3)
    table = adaptability_table(cases, ["fs+h"])
    assert table is not None and "| fs+h | 2/3 | 1/3 |" in table
    again = CaseRecord.from_json(json.loads(json.dumps(cases[0].to_json())), "x")
    assert again.right_tools == ("hit", "screw")


def test_a_capped_run_says_its_means_are_lower_bounds(tmp_path: Path) -> None:
    capped = _report(tmp_path, {"budget": 10, "cases": CASES})
    assert "Cases stopped after 10 failed attempts (`--budget 10`;" in capped
    assert "restricted means" in capped and "lower bounds" in capped
    uncapped = _report(tmp_path, {"budget": None, "cases": CASES})
    assert "lower bounds" not in uncapped
    assert "(`--budget 3`;" in _report(tmp_path, {"options": {"budget": 3}, "cases": CASES})
    assert "Metrics beside the oracle and random" in uncapped
