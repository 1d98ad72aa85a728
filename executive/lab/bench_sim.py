"""The simulated benchmark: every scene of a suite under every search config, run by the executive.

A case is one (scene, config) pair: :func:`run_case` runs the scene's scenario end to end with
:func:`executive.runner.run_scenario` (perceive, score, plan, join, use, replan), the search
configured exactly as the same name in :data:`planner.benchmark.CONFIGS`, so FS+H, H, FS, UCS,
wA*+FF and eHC+FF mean what they mean in ``bench real``. The record has ``bench real``'s fields
plus wall and simulated seconds and the tool built. Physics decides every attempt; runs are
seeded, so a case gives the same record (minus :data:`WALL_CLOCK_FIELDS`) in any process.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from toolsmith.executive.behaviours.base import ExecutiveSettings
from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.suite_manifest import MANIFEST_FILE, read_suite_folder
from toolsmith.planner.benchmark import config_named
from toolsmith.planner.case_record import CaseAttempt, CaseRecord, SimAttempt, SimCase, TaskChoice

if TYPE_CHECKING:
    from toolsmith.executive.live_scores import ScoringComponents
    from toolsmith.executive.runner import RunResult

SEARCH_TIME_LIMIT_S = 120.0
"""Per-search wall-clock limit, as ``bench real``'s default."""

WALL_CLOCK_FIELDS = ("wall_s", "search_seconds", "phases_wall_s")
"""Record fields (and the attempts' ``seconds``) that differ between runs of the same case."""


@dataclass(frozen=True)
class SuiteScene:
    """One accepted scene of a suite folder.

    Attributes:
        name: The scenario's name (the case name).
        tool: The tool its task needs.
        file: Its scenario JSON.
        truth: The physics-verified construction ``(action_part, handle)``, or None.
    """

    name: str
    tool: str
    file: Path
    truth: tuple[str, str] | None


@dataclass(frozen=True)
class SuiteListing:
    """A suite folder's scenes.

    Attributes:
        suite: The suite's name from its manifest.
        folder: The folder.
        scenes: The accepted scenes, in manifest order.
    """

    suite: str
    folder: Path
    scenes: tuple[SuiteScene, ...]


def first_per_tool(listing: SuiteListing, per_tool: int) -> SuiteListing:
    """Return ``listing`` with only the first ``per_tool`` scenes of each tool."""
    kept: list[SuiteScene] = []
    for scene in listing.scenes:
        if sum(s.tool == scene.tool for s in kept) < per_tool:
            kept.append(scene)
    return SuiteListing(listing.suite, listing.folder, tuple(kept))


def list_scenes(folder: Path) -> SuiteListing:
    """Read a ``toolsmith suite build`` folder's manifest and return its accepted scenes.

    Raises:
        ExecutiveError: No folder, no or malformed manifest, a missing scene file, no scenes.
    """
    manifest, accepted = read_suite_folder(folder, "--suite")
    scenes = []
    for where, entry in accepted:
        file = folder / str(entry.file)
        if not file.is_file():
            raise ExecutiveError(f"{where}: scenario file {file} is missing")
        truth = entry.truth
        pair = (truth.action_part, truth.handle) if truth is not None else None
        scenes.append(SuiteScene(entry.scenario, str(entry.tool), file, pair))
    if not scenes:
        raise ExecutiveError(f"--suite: {folder / MANIFEST_FILE}: no accepted scenes")
    return SuiteListing(manifest.name_or(folder), folder, tuple(scenes))


def executive_settings(
    config_name: str, budget: int | None, escalate: bool = True
) -> ExecutiveSettings:
    """Return the executive's settings for a benchmark config (its search from ``CONFIGS``).

    ``escalate=False`` keeps trusting the sensors (the paper's trusted columns).

    Raises:
        PlannerError: Unknown config name (the known ones listed).
    """
    search = dataclasses.replace(config_named(config_name), time_limit_s=SEARCH_TIME_LIMIT_S)
    return ExecutiveSettings(budget=budget, search=search, escalate=escalate)


@functools.lru_cache(maxsize=2)
def _components(models: Path) -> ScoringComponents:
    """Load the perception models once per worker process."""
    from toolsmith.executive.live_scores import load_components

    return load_components(models)


def run_case(
    scene: SuiteScene,
    config_name: str,
    models: Path,
    budget: int | None = None,
    escalate: bool = True,
) -> CaseRecord:
    """Run one scene under one config with the executive and return its case record.

    Args:
        scene: The scene.
        config_name: A name in :data:`planner.benchmark.CONFIGS`.
        models: The ``toolsmith train`` folder of the perception models.
        budget: Failed attempts after which the case stops; None: no cap.
        escalate: Search the sensor-rejected pairs by shape once the trusted ones run out.

    Returns:
        ``bench real``'s case fields (tool, domain, case, config, success, trusted_success,
        failed_attempts, status, nodes_expanded, plan_length, search_seconds, attempts) plus
        seed, truth, wall_s, sim_s, phases_wall_s, tool_built, first_tool (the tool the first
        attempt built) and task (the scenario's task: its tool, or an adaptability task).
    """
    from toolsmith.executive.runner import run_scenario
    from toolsmith.worlds.scenario import load_scenario

    scenario = load_scenario(str(scene.file))
    result = run_scenario(
        scenario,
        _components(models),
        executive_settings(config_name, budget, escalate),
        handle_interrupts=False,
    )
    return case_record(scene, config_name, scenario.domain, result, scenario.task.tool)


def case_record(
    scene: SuiteScene,
    config_name: str,
    domain: str,
    result: RunResult,
    task: str | None = None,
) -> CaseRecord:
    """Turn a run's result (its attempts and searches) into the case record.

    ``task`` is the scenario's task (default the scene's tool).
    """
    searched = {s.n: s for s in result.searches if s.status != "edited"}
    attempts = tuple(
        CaseAttempt(
            a.construction.action_part,
            a.construction.handle,
            a.construction.trust,
            a.construction.phi,
            searched[a.n].expanded if a.n in searched else 0,
            searched[a.n].seconds if a.n in searched else 0.0,
            SimAttempt(a.outcome, a.reason, round(a.t_sim, 4)),
        )
        for a in result.attempts
    )
    built = [a for a in result.attempts if not a.failed]
    adopted = [s for s in result.searches if s.actions]
    sim = SimCase(
        seed=result.seed,
        truth=scene.truth,
        reason=result.reason,
        wall_s=round(result.wall_s, 3),
        sim_s=round(result.sim_s, 4),
        phases_wall_s={k: round(v, 3) for k, v in sorted(result.phases.items())},
        tool_built=built[-1].construction.tool if built else None,
        choice=TaskChoice(
            result.attempts[0].construction.tool if result.attempts else None, task or scene.tool
        ),
    )
    return CaseRecord(
        tool=scene.tool,
        domain=domain,
        case=scene.name,
        config=config_name,
        success=result.success,
        trusted_success=result.success and bool(built) and built[-1].construction.trust,
        failed_attempts=result.failed_attempts,
        status=result.outcome,
        nodes_expanded=result.nodes_expanded,
        plan_length=adopted[-1].actions if adopted else 0,
        search_seconds=round(sum(s.seconds for s in result.searches), 6),
        attempts=attempts,
        sim=sim,
    )


def without_wall_clock(record: Mapping[str, object]) -> dict[str, object]:
    """Return a stored record without the fields that depend on wall-clock time (to compare)."""
    out = {k: v for k, v in record.items() if k not in WALL_CLOCK_FIELDS}
    attempts = record.get("attempts", [])
    assert isinstance(attempts, list)
    out["attempts"] = [{k: v for k, v in a.items() if k != "seconds"} for a in attempts]
    return out
