"""The simulated benchmark: every scene of a suite under every search config, run by the executive.

A case is one (scene, config) pair: :func:`run_case` runs the scene's scenario end to end with
:func:`executive.runner.run_scenario` (perceive, score, plan, join, use, replan), the search
configured exactly as the same name in :data:`planner.benchmark.CONFIGS`, so FS+H, H, FS, UCS,
wA*+FF and eHC+FF mean what they mean in ``bench real``; the baselines of
:data:`planner.rankings.RANKINGS` (random, shape, material, memo, oracle) run FS+H's search
with their ranking in place of the feature score. With ``seeds`` N, every scene runs as its
first N perturbed copies (the copies its truth was decided over), each a case of its own.
The record has ``bench real``'s fields plus wall and simulated seconds and the tool built.
Physics decides every attempt; runs are seeded, so a case gives the same record (minus
:data:`WALL_CLOCK_FIELDS`) in any process.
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
from toolsmith.executive.lab.suite_manifest import (
    MANIFEST_FILE,
    SceneEntry,
    SuiteManifest,
    read_suite_folder,
)
from toolsmith.planner.benchmark import config_named
from toolsmith.planner.case_record import CaseAttempt, CaseRecord, SimAttempt, SimCase, TaskChoice
from toolsmith.planner.rankings import RANKINGS, Key, Ranking
from toolsmith.worlds.suites import COPIES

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
        truth: The best working construction ``(action_part, handle)``, or None.
        working: Every working construction ``(tool, action_part, handle, success_rate)``.
        memo: ``memo``'s table: (tool, action_part, handle) -> how often it worked in another
            suite, as pairs; empty unless a memo baseline runs.
        base: The suite scene a copy's case copies ("" when the case is the scene itself).
    """

    name: str
    tool: str
    file: Path
    truth: tuple[str, str] | None
    working: tuple[tuple[str, str, str, float], ...] = ()
    memo: tuple[tuple[Key, float], ...] = ()
    base: str = ""

    @property
    def scene(self) -> str:
        """The suite scene's name (a copy's case counts as its scene)."""
        return self.base or self.name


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
    """Return ``listing`` with the first ``per_tool`` scenes of each tool (all their copies)."""
    kept: list[SuiteScene] = []
    for scene in listing.scenes:
        scenes = {s.scene for s in kept if s.tool == scene.tool}
        if scene.scene in scenes or len(scenes) < per_tool:
            kept.append(scene)
    return SuiteListing(listing.suite, listing.folder, tuple(kept))


def list_scenes(folder: Path, seeds: int = COPIES) -> SuiteListing:
    """Read a ``toolsmith suite build`` folder's manifest and return its accepted scenes.

    Args:
        folder: The suite folder.
        seeds: Run each scene as its first ``seeds`` perturbed copies (case names
            ``<scene>-copy<k>``); a scene without copies (a hand-written manifest) runs once.

    Raises:
        ExecutiveError: No folder, no or malformed manifest, a missing scene file, no scenes,
            fewer copies than ``seeds``.
    """
    if seeds < 1:
        raise ExecutiveError(f"--seeds must be >= 1, got {seeds}")
    manifest, accepted = read_suite_folder(folder, "--suite")
    scenes = []
    for where, entry in accepted:
        working = tuple((w.tool, w.action_part, w.handle, w.success_rate)
                        for w in entry.working_pairs or ())  # fmt: skip
        truth = entry.truth
        pair = (truth.action_part, truth.handle) if truth is not None else None
        if working:
            pair = (working[0][1], working[0][2])
        elif truth is not None:  # a retired fixed-pair suite: its designated pair worked
            working = ((truth.tool or str(entry.tool), truth.action_part, truth.handle, 1.0),)
        files = [(entry.scenario, folder / str(entry.file))]
        if entry.copies:
            if len(entry.copies) < seeds:
                raise ExecutiveError(f"{where}: copies: {len(entry.copies)}, fewer than --seeds "
                                     f"{seeds}")  # fmt: skip
            files = [(f"{entry.scenario}-copy{k}", folder / c)
                     for k, c in enumerate(entry.copies[:seeds])]  # fmt: skip
        for name, file in files:
            if not file.is_file():
                raise ExecutiveError(f"{where}: scenario file {file} is missing")
            scenes.append(SuiteScene(name, str(entry.tool), file, pair, working, (),
                                     entry.scenario if entry.copies else ""))  # fmt: skip
    if not scenes:
        raise ExecutiveError(f"--suite: {folder / MANIFEST_FILE}: no accepted scenes")
    return SuiteListing(manifest.name_or(folder), folder, tuple(scenes))


def memo_table(folder: Path, suite: Path) -> tuple[tuple[Key, float], ...]:
    """Return ``memo``'s table from another suite: how often each construction worked there.

    The values are the shares of that suite's accepted scenes in which the construction (tool,
    action part, handle), the tool's handle (tool, "", handle) and the tool's action part
    (tool, action part, "") worked (a retired suite's designated pair counts as working).

    Args:
        folder: The other suite.
        suite: The suite the sweep runs (refused when the two share scenes).

    Raises:
        ExecutiveError: No or a malformed manifest, a suite derived from the other (a fault
            suite and its source hold the same scenes), or no working pair at all.
    """
    if not (folder / MANIFEST_FILE).is_file():
        raise ExecutiveError(f"--memo-from: {folder}: no {MANIFEST_FILE}")
    manifest = SuiteManifest.read(folder / MANIFEST_FILE)
    runs = SuiteManifest.read(suite / MANIFEST_FILE) if (suite / MANIFEST_FILE).is_file() else None
    if runs is not None and _shared_scenes(manifest, runs, folder, suite):
        raise ExecutiveError(f"--memo-from: {folder} holds the scenes of {suite} (one is derived "
                             "from the other): give a suite of other scenes")  # fmt: skip
    scenes = [e for _, e in manifest.accepted_scenes()]
    counts: dict[Key, int] = {}
    for entry in scenes:
        keys: set[Key] = set()
        for tool, part, handle in _worked(entry):
            keys |= {(tool, part, handle), (tool, "", handle), (tool, part, "")}
        for key in keys:
            counts[key] = counts.get(key, 0) + 1
    if not counts:
        raise ExecutiveError(f"--memo-from: {folder}: no working pair in any scene to memorise")
    return tuple(sorted((k, v / len(scenes)) for k, v in counts.items()))


def _worked(entry: SceneEntry) -> list[Key]:
    """Return the constructions that worked in a scene (a retired suite's designated pair)."""
    if entry.working_pairs:
        return [(w.tool, w.action_part, w.handle) for w in entry.working_pairs]
    truth = entry.truth
    if truth is None:
        return []
    return [(truth.tool or str(entry.tool), truth.action_part, truth.handle)]


def _shared_scenes(first: SuiteManifest, second: SuiteManifest, a: Path, b: Path) -> bool:
    """Whether two suites hold the same scenes (folder, derivation, or drawn worlds).

    The same folder, one derived from the other (``source_suite``), or a scene or copy of one
    drawn as one of the other (the same world seed and objects). Scene names do not count: the
    rebuilt paper-sim names its scenes as the retired one did.
    """
    if a.resolve() == b.resolve():
        return True
    if first.source_suite in {b.name, second.name_or(b)}:
        return True
    if second.source_suite in {a.name, first.name_or(a)}:
        return True
    return bool(_drawn_scenes(first, a) & _drawn_scenes(second, b))


def _drawn_scenes(manifest: SuiteManifest, folder: Path) -> set[tuple[int, tuple[str, ...]]]:
    """Return (world seed, sorted object names) of every accepted scene and copy of a suite."""
    from toolsmith.worlds.scenario import load_scenario

    drawn = set()
    for _, entry in manifest.accepted_scenes():
        for name in (str(entry.file), *(entry.copies or ())):
            path = folder / name
            if path.is_file():
                scenario = load_scenario(path)
                drawn.add((scenario.seed, tuple(sorted(scenario.object_names))))
    return drawn


def with_memo(listing: SuiteListing, table: tuple[tuple[Key, float], ...]) -> SuiteListing:
    """Return ``listing`` with every scene carrying ``memo``'s table."""
    scenes = tuple(dataclasses.replace(s, memo=table) for s in listing.scenes)
    return SuiteListing(listing.suite, listing.folder, scenes)


def scene_ranking(scene: SuiteScene, name: str, seed: int) -> Ranking:
    """Return the baseline ranking ``name`` of one scene, seeded by its world seed."""
    if name == "oracle":
        return Ranking(name, seed, {(t, a, h): r for t, a, h, r in scene.working})
    if name == "memo":
        return Ranking(name, seed, dict(scene.memo))
    return Ranking(name, seed)


def config_search(name: str) -> str:
    """Return the planner config a bench config searches with (FS+H for the baselines)."""
    return "fs+h" if name in RANKINGS else name


def executive_settings(
    config_name: str,
    budget: int | None,
    escalate: bool = True,
    ranking: Ranking | None = None,
) -> ExecutiveSettings:
    """Return the executive's settings for a benchmark config (its search from ``CONFIGS``).

    ``escalate=False`` keeps trusting the sensors (the paper's trusted columns); a baseline's
    ``ranking`` replaces the feature score, with FS+H's search.

    Raises:
        PlannerError: Unknown config name (the known ones listed).
    """
    search = dataclasses.replace(config_named(config_search(config_name)),
                                 time_limit_s=SEARCH_TIME_LIMIT_S)  # fmt: skip
    return ExecutiveSettings(budget=budget, search=search, escalate=escalate, ranking=ranking)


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
        config_name: A name in :data:`planner.benchmark.CONFIGS` or
            :data:`planner.rankings.RANKINGS`.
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
    ranking = scene_ranking(scene, config_name, scenario.seed) if config_name in RANKINGS else None
    result = run_scenario(
        scenario,
        _components(models),
        executive_settings(config_name, budget, escalate, ranking),
        handle_interrupts=False,
    )
    right = None
    if scenario.task.adaptive and scene.working:
        right = tuple(sorted({tool for tool, _, _, _ in scene.working}))
    return case_record(scene, config_name, scenario.domain, result, scenario.task.tool, right)


def case_record(
    scene: SuiteScene,
    config_name: str,
    domain: str,
    result: RunResult,
    task: str | None = None,
    right_tools: tuple[str, ...] | None = None,
) -> CaseRecord:
    """Turn a run's result (its attempts and searches) into the case record.

    ``task`` is the scenario's task (default the scene's tool); ``right_tools`` the tools that
    work in an adaptability scene.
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
            result.attempts[0].construction.tool if result.attempts else None,
            task or scene.tool,
            right_tools,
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
