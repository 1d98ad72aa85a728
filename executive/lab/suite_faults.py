"""Failure-injection suites: copies of a built suite whose sensors lie about its working pairs.

For every accepted scene of a ``toolsmith suite build`` folder, :func:`build_fault_suite`
writes a copy whose scenario ``faults`` make every pair that succeeded in any of the scene's
trials (the working pairs and those that worked in 1 of 3; a retired suite's designated pair)
rejected while the sensors are trusted, in every perturbed copy ``bench sim`` runs, so that
only a planner that escalates to trust = false (shape-only scores) finds one, as in the
paper's Table 3. A pair that
attaches magnetically gets its handle's magnets undeclared; any other gets a lying spectrum on
its action part, of a material the tool cannot use (for a screwdriver handle preferably one it
cannot pierce either).

Each candidate fault is checked without the physics of the join and the use: the executive's
data branch (perceive, scan, score; :func:`executive.trees.run_tree.create_gather_tree`) runs
on each faulted copy, and :func:`planner.feature_score.score_candidate` scores the target pair
from the live scores, as the planner does. The fault is kept when the trusted score is ``-inf``
and the trust = false score is finite; otherwise the next candidate is tried. The targets are
faulted one after another, each keeping the faults found for the earlier ones. The
physics truth is the source scene's: the verification file is the source's, plus a ``faults``
record, and the scene's perturbed copies are the source's with the same faults.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.json_files import write_json_atomic
from toolsmith.executive.lab.progress import SceneEvent
from toolsmith.executive.lab.scene_records import read_verification, write_verification
from toolsmith.executive.lab.suite_manifest import (
    MANIFEST_FILE,
    SceneEntry,
    SuiteManifest,
    check_suite_folder,
    read_suite_folder,
)
from toolsmith.planner.feature_score import TOOLS
from toolsmith.worlds.scenario import Construction, Scenario, SensorFaults, load_scenario
from toolsmith.worlds.suites import scenario_json

if TYPE_CHECKING:
    from toolsmith.executive.live_scores import LiveScoreSource, ScoringComponents
    from toolsmith.worlds.catalogue import Catalogue

FAULTS_SUITE = "faults-sim"
"""The name of every failure-injection suite (its scenes are named ``faults-sim-<tool>-NN``)."""


@dataclass(frozen=True)
class FaultCheck:
    """What the sensors say about the designated pair of a faulted scene.

    Attributes:
        faults: The injected faults.
        trusted: The pair's trusted score (``-inf``: rejected), or None when perception failed.
        untrusted: The pair's trust = false score (lambda1 * shape), or None likewise.
        note: Why the check failed, for people ("" when it ran).
        copy: The perturbed copy the check ran on (None: the scene itself, a retired suite's).
    """

    faults: SensorFaults
    trusted: float | None
    untrusted: float | None
    note: str = ""
    copy: int | None = None

    @property
    def rejected(self) -> bool:
        """Whether the trusted score rejects the pair and the trust = false score keeps it."""
        return (
            self.trusted is not None
            and self.untrusted is not None
            and self.trusted == -math.inf
            and math.isfinite(self.untrusted)
        )

    def to_json(self) -> dict[str, Any]:
        """Return the record of one tried candidate (``-inf`` written as null, rejected true)."""
        return {
            "faults": self.faults.to_json(),
            "trusted_phi": _finite_or_none(self.trusted),
            "trusted_rejected": self.trusted == -math.inf,
            "untrusted_phi": _finite_or_none(self.untrusted),
            "rejected_when_trusted_only": self.rejected,
            "note": self.note,
            "copy": self.copy,
        }


def _finite_or_none(value: float | None) -> float | None:
    """Return ``value`` rounded when finite, else None."""
    return round(value, 6) if value is not None and math.isfinite(value) else None


def lie_materials(tools: Sequence[str], piercing_handle: bool) -> list[str]:
    """Return the materials to lie with about an action part for ``tools``, best first.

    Only materials none of the tools can use (not in ``SUITABLE_MATERIALS[tool]``), those the
    material classifier knows first; for a screwdriver handle the ones it cannot pierce first.
    """
    from toolsmith.perception.io.score_tables import SUITABLE_MATERIALS
    from toolsmith.perception.material.data import MATERIAL_CLASSES
    from toolsmith.worlds.materials import MATERIALS

    known = [m for m in MATERIAL_CLASSES if m in MATERIALS]
    ordered = known + [m for m in MATERIALS if m not in known]
    unusable = [m for m in ordered if not any(m in SUITABLE_MATERIALS[t] for t in tools)]
    if piercing_handle:
        unusable.sort(key=lambda m: MATERIALS[m].pierceable)
    return unusable


def fault_candidates(
    truth: Construction, tools: Sequence[str], catalogue: Catalogue
) -> list[SensorFaults]:
    """Return the faults to try on a scene, best first, to make ``truth`` trusted-rejected.

    A magnetic pair first gets its handle's magnets undeclared; then (and for any other pair)
    the action part's spectrum lies, one material of :func:`lie_materials` at a time.
    """
    from toolsmith.manipulation.skills.attachments import join_kind

    handle = catalogue.spec(truth.handle)
    candidates = []
    if join_kind(handle) == "magnetic":
        candidates.append(SensorFaults(undeclared_magnets=(truth.handle,)))
    for material in lie_materials(tools, handle.piercing_tool):
        candidates.append(SensorFaults(spectra={truth.action_part: material}))
    return candidates


def perceived_scores(scenario: Scenario, components: ScoringComponents) -> LiveScoreSource | str:
    """Run the executive's data branch (perceive, scan, score) on ``scenario``.

    Returns:
        The live score source, or why the branch failed.
    """
    import py_trees

    from toolsmith.executive import blackboard_keys as keys
    from toolsmith.executive.behaviours.base import ExecutiveSettings, RunClock
    from toolsmith.executive.behaviours.robot import build_services
    from toolsmith.executive.operator import AutoApprove
    from toolsmith.executive.trace import NullTrace
    from toolsmith.executive.trees.run_tree import create_gather_tree
    from toolsmith.worlds.world import World

    status = py_trees.common.Status
    with World.create(scenario) as world:
        # told the true places, as when the shipped faults-sim was derived: the faults depend
        # on the scene's perception, not on a run's jitter
        settings = ExecutiveSettings(prior_jitter_m=0.0)
        services = build_services(world, components, settings, AutoApprove(), NullTrace(), None,
                                  RunClock())  # fmt: skip
        keys.reset_blackboard(services.grounded.task.initial_state)
        tree = create_gather_tree()
        for node in tree.iterate():
            node.setup(services=services)
        while tree.status not in (status.SUCCESS, status.FAILURE):
            tree.tick_once()
        if tree.status == status.FAILURE:
            failed = [n for n in tree.iterate() if n.status == status.FAILURE and not n.children]
            return f"{failed[0].name}: {failed[0].feedback_message}" if failed else "gather failed"
        reader = py_trees.blackboard.Client(name="suite faults")
        reader.register_key(key=keys.SCORES, access=keys.READ)
        source: LiveScoreSource = reader.get(keys.SCORES)
        return source


def check_faults(
    scenario: Scenario, truth: Construction, tools: Sequence[str], components: ScoringComponents
) -> FaultCheck:
    """Perceive and score a faulted scene and score its designated pair as the planner does.

    Args:
        scenario: The scene with its faults.
        truth: The designated pair.
        tools: The tool-use actions the pair may be built for (the best score counts).
        components: The perception components.

    Returns:
        The pair's trusted and trust = false scores.
    """
    from toolsmith.planner.feature_score import FeatureWeights, score_candidate

    source = perceived_scores(scenario, components)
    if isinstance(source, str):
        return FaultCheck(scenario.faults, None, None, f"perception failed: {source}")
    part, handle = source.features(truth.action_part), source.features(truth.handle)
    scored = [score_candidate(t, part, handle, FeatureWeights()) for t in tools]
    return FaultCheck(
        scenario.faults, max(c.score for c in scored), max(c.shape_score for c in scored)
    )


FaultEvent = SceneEvent
"""Progress of a fault-suite build; kinds: ``tried`` (a candidate was checked), ``scene`` (a
scene written and accepted), ``failed`` (no candidate rejects its pair)."""


FaultCallback = Callable[[FaultEvent], None]


@dataclass(frozen=True)
class SourceScene:
    """An accepted scene of the source suite, as its manifest entry and files give it.

    Attributes:
        entry: Its manifest entry.
        scenario_file: Its scenario JSON.
        verification_file: Its verification JSON.
        truth: Its best working pair, with its tool.
        targets: The pairs the faults target: every pair that succeeded in any copy (the
            working pairs, and those that worked in 1 of 3, which a trusted planner could
            otherwise solve a copy with), most successes first (a retired suite's designated
            pair alone).
    """

    entry: SceneEntry
    scenario_file: Path
    verification_file: Path
    truth: Construction
    targets: tuple[Construction, ...] = ()


def read_source(folder: Path) -> tuple[SuiteManifest, list[SourceScene]]:
    """Read a built suite's manifest and return it with its accepted scenes.

    Raises:
        ExecutiveError: No folder or manifest, a malformed manifest or entry, a missing file
            (messages start with ``--from``).
    """
    keys = ("scenario", "tool", "file", "verification")
    manifest, accepted = read_suite_folder(folder, "--from", keys)
    scenes = []
    for where, entry in accepted:
        files = (folder / str(entry.file), folder / str(entry.verification))
        # A retired fixed-pair suite names its designated pair instead of working pairs.
        target = entry.working_pairs[0].construction if entry.working_pairs else entry.truth
        if target is None:
            raise ExecutiveError(f"{where}: working_pairs: missing required field")
        for file in (*files, *(folder / c for c in entry.copies or ())):
            if not file.is_file():
                raise ExecutiveError(f"{where}: {file} is missing")
        targets = _succeeding(files[1]) or (target,)
        scenes.append(SourceScene(entry, *files, target, targets))
    return manifest, scenes


def _succeeding(verification_file: Path) -> tuple[Construction, ...]:
    """Return every pair of a verification that succeeded in some trial, most successes first."""
    pairs = read_verification(verification_file).verification.pairs
    succeeded = [p for p in pairs if p.successes > 0]
    succeeded.sort(key=lambda p: -p.successes)  # stable: the file's order among equals
    return tuple(p.construction for p in succeeded)


def fault_scene_name(source_suite: str, name: str) -> str:
    """Return the fault scene's name: ``paper-sim-hit-03`` -> ``faults-sim-hit-03``."""
    prefix = f"{source_suite}-"
    return FAULTS_SUITE + "-" + (name[len(prefix) :] if name.startswith(prefix) else name)


def build_fault_suite(
    source: Path,
    out: Path,
    components: ScoringComponents,
    on_event: FaultCallback | None = None,
) -> SuiteManifest:
    """Write the failure-injection copy of the suite in ``source`` into ``out``.

    Args:
        source: A ``toolsmith suite build`` folder.
        out: The folder the scene, verification and manifest files go to.
        components: The perception components the checks score with.
        on_event: Progress callback.

    Returns:
        The manifest (also written to ``out/manifest.json``), shaped as ``suite build``'s.

    Raises:
        ExecutiveError: A bad source folder (see :func:`read_source`), ``out`` is a file or
            holds another suite than the faulted copy of this source suite.
    """
    from toolsmith.worlds.catalogue import load_catalogue

    if out.exists() and not out.is_dir():
        raise ExecutiveError(f"--out: {out} is a file, expected a folder")
    if out.resolve() == source.resolve():
        raise ExecutiveError(f"--out: {out} is the --from folder; write the copy elsewhere")
    manifest, scenes = read_source(source)
    emit = on_event or (lambda event: None)
    source_suite = manifest.name_or(source)
    check_suite_folder(out, FAULTS_SUITE, source_suite=source_suite)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    catalogue = load_catalogue()
    entries = [_fault_scene(s, source_suite, out, components, catalogue, emit) for s in scenes]
    document = SuiteManifest(
        tuple(entries),
        suite=FAULTS_SUITE,
        source=str(source),
        source_suite=source_suite,
        seed=manifest.seed,
        tools=manifest.tools,
        per_tool=manifest.per_tool,
        objects=manifest.objects,
        seconds=round(time.perf_counter() - started, 3),
    ).counted()
    document.write(out / MANIFEST_FILE)
    return document


def _fault_scene(
    scene: SourceScene,
    source_suite: str,
    out: Path,
    components: ScoringComponents,
    catalogue: Catalogue,
    emit: FaultCallback,
) -> SceneEntry:
    """Find the faults of one scene, write its scenario and verification; return its entry."""
    started = time.perf_counter()
    name = fault_scene_name(source_suite, scene.entry.scenario)
    uses = load_scenario(scene.scenario_file).task.uses
    scene_file, check_file = out / f"{name}.json", out / f"{name}.verification.json"
    tried, faults, missed = _try_faults(scene, name, scene_file, uses, components, catalogue, emit)
    accepted = missed is None
    if accepted:
        count = len(scene.targets)
        where = f" in all {len(scene.entry.copies)} copies" if scene.entry.copies else ""
        reason = f"{_injected(faults)} " + (
            f"rejects the pair while trusted{where}"
            if count == 1
            else f"rejects all {count} pairs that succeeded while trusted{where}"
        )
    else:
        assert missed is not None
        reason = f"no fault rejects {missed.action_part} on {missed.handle} ({len(tried)} tried)"
    source = read_verification(scene.verification_file)
    copies = _faulted_copies(scene, name, out, source.verification.copies, faults)
    record = _faults_record(scene, tried, accepted, reason, faults)
    seconds = round(time.perf_counter() - started, 3)
    moved = dataclasses.replace(source.verification, copies=copies)
    verification = dataclasses.replace(source, verification=moved,
                                       faults={**record, "seconds": seconds})  # fmt: skip
    write_verification(check_file, verification)
    emit(FaultEvent("scene" if accepted else "failed", name, reason))
    return SceneEntry(
        scenario=name,
        tool=scene.entry.tool,
        file=scene_file.name,
        verification=check_file.name,
        accepted=accepted,
        reason=reason,
        source_scenario=scene.entry.scenario,
        faults=faults,
        truth=scene.entry.truth,
        objects=scene.entry.objects,
        working_pairs=scene.entry.working_pairs,
        copies=copies or None,
        pairs_tried=len(verification.verification.pairs),
        candidates_tried=len(tried),
        seconds=seconds,
    )


def _faulted_copies(
    scene: SourceScene, name: str, out: Path, copies: Sequence[str], faults: SensorFaults
) -> tuple[str, ...]:
    """Write the source scene's perturbed copies with the faults; return their file names."""
    folder = scene.scenario_file.parent
    written = []
    for k, copy_name in enumerate(copies):
        source = load_scenario(folder / copy_name)
        faulted = dataclasses.replace(source, name=f"{name}-copy{k}", source=None, faults=faults)
        written.append(f"{name}.copy{k}.json")
        write_json_atomic(out / written[-1], scenario_json(faulted))
    return tuple(written)


def _try_faults(
    scene: SourceScene,
    name: str,
    scene_file: Path,
    uses: Sequence[str],
    components: ScoringComponents,
    catalogue: Catalogue,
    emit: FaultCallback,
) -> tuple[list[FaultCheck], SensorFaults, Construction | None]:
    """Find faults that make every target pair trusted-rejected, one target after another.

    Each target keeps the faults found for the earlier ones and adds its own first candidate
    that rejects it in every perturbed copy (a candidate lying about an object the earlier
    faults already lie about is skipped); the scene file holds the world being checked.

    Returns:
        The checks in order, the faults found, and the first target no candidate rejects (None
        when every one is rejected).
    """
    # The scene is the source scene, renamed, with the faults: physics sees the same world.
    renamed = dataclasses.replace(load_scenario(scene.scenario_file), name=name, source=None)
    # The copies are what bench sim runs, so every check runs on each of them (a retired
    # suite's scene, without copies, on itself).
    folder = scene.scenario_file.parent
    copies = [load_scenario(folder / c) for c in scene.entry.copies or ()]
    tried: list[FaultCheck] = []
    found = SensorFaults()

    def check(target: Construction, tools: Sequence[str], faults: SensorFaults) -> bool:
        worlds: list[tuple[int | None, Scenario]] = list(enumerate(copies)) or [(None, renamed)]
        for k, world in worlds:
            faulted = dataclasses.replace(world, name=name if k is None else f"{name}-copy{k}",
                                          source=None, faults=faults)  # fmt: skip
            write_json_atomic(scene_file, scenario_json(faulted))
            result = check_faults(load_scenario(scene_file), target, tools, components)
            tried.append(dataclasses.replace(result, copy=k))
            emit(FaultEvent("tried", name, _describe(tried[-1])))
            if not result.rejected:
                return False
        return True

    write_json_atomic(scene_file, scenario_json(renamed))
    for target in scene.targets:
        pair = Construction(target.action_part, target.handle)
        tool = target.tool or str(scene.entry.tool)
        tools = (tool,) if tool in TOOLS else tuple(uses)
        if found != SensorFaults() and check(pair, tools, found):
            continue
        for candidate in fault_candidates(pair, tools, catalogue):
            merged = _merged(found, candidate)
            if merged is not None and check(pair, tools, merged):
                found = merged
                break
        else:
            return tried, found, pair
    write_json_atomic(scene_file, scenario_json(dataclasses.replace(renamed, faults=found)))
    return tried, found, None


def _merged(first: SensorFaults, second: SensorFaults) -> SensorFaults | None:
    """Return both faults together, or None when they lie differently about one object."""
    for obj, material in second.spectra.items():
        if first.spectra.get(obj, material) != material:
            return None
    magnets = tuple(dict.fromkeys((*first.undeclared_magnets, *second.undeclared_magnets)))
    return SensorFaults(spectra={**first.spectra, **second.spectra}, undeclared_magnets=magnets)


def _faults_record(
    scene: SourceScene,
    tried: Sequence[FaultCheck],
    accepted: bool,
    reason: str,
    faults: SensorFaults,
) -> dict[str, Any]:
    """Return the ``faults`` record of a verification file (without its seconds).

    ``trusted_phi`` and ``untrusted_phi`` are the last check's (its target's scores).
    """
    last = tried[-1] if tried else None
    return {
        "source_scene": scene.entry.scenario,
        "source_file": str(scene.scenario_file),
        "accepted": accepted,
        "reason": reason,
        "targets": [[t.action_part, t.handle, t.tool] for t in scene.targets],
        "injected": faults.to_json(),
        "trusted_phi": _finite_or_none(last.trusted) if last else None,
        "untrusted_phi": _finite_or_none(last.untrusted) if last else None,
        "tried": [c.to_json() for c in tried],
    }


def _injected(faults: SensorFaults) -> str:
    """Return the faults for people, e.g. ``coin reads as foam``."""
    lies = [f"{name} reads as {material}" for name, material in faults.spectra.items()]
    lies += [f"{name}'s magnets undeclared" for name in faults.undeclared_magnets]
    return ", ".join(lies) or "no fault"


def _describe(check: FaultCheck) -> str:
    """Return one tried candidate for people."""
    if check.note:
        return f"{_injected(check.faults)}: {check.note}"

    def phi(value: float | None) -> str:
        return "-inf" if value == -math.inf else f"{value:.3f}" if value is not None else "?"

    verdict = "rejected while trusted" if check.rejected else "not rejected"
    return (
        f"{_injected(check.faults)}: trusted {phi(check.trusted)}, "
        f"trust=false {phi(check.untrusted)}: {verdict}"
    )
