"""Suite builds: draw scenes, keep those physics verifies with one tool, write the manifest.

Each scene of a suite is drawn (:func:`worlds.suites.generate_scene`) and verified
(:func:`~toolsmith.executive.lab.scene_verification.verify_scene`); a rejected draw is redrawn,
a bounded number of seeded attempts. The accepted scene's scenario and verification files and
the suite's :class:`~toolsmith.executive.lab.suite_manifest.SuiteManifest` go to the output
folder; a build that finds a scene already written skips it, so an interrupted build resumes.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from toolsmith.executive.lab.json_files import write_json_atomic
from toolsmith.executive.lab.progress import SceneEvent
from toolsmith.executive.lab.scene_records import (
    RejectedDraws,
    VerificationFile,
    read_rejected,
    read_verification,
    write_rejected,
    write_verification,
)
from toolsmith.executive.lab.scene_verification import (
    SETTLE_CHECK_S,
    PairCallback,
    PairOutcome,
    pair_pool,
    rival_distractors,
    verify_scene,
)
from toolsmith.executive.lab.suite_manifest import (
    BUILD_STAMP,
    MANIFEST_FILE,
    SceneEntry,
    SuiteManifest,
    check_suite_folder,
    write_build_stamp,
)
from toolsmith.worlds.catalogue import load_catalogue
from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.scenario import load_scenario
from toolsmith.worlds.suites import (
    EXCLUDE_RIVALS,
    SuiteSpec,
    designated_tool,
    generate_scene,
    scenario_json,
    scene_name,
)

BuildEvent = SceneEvent
"""Progress of a suite build; kinds: ``pair`` (a pair verified), ``rejected`` (a drawn scene was
redrawn), ``scene`` (a scene accepted and written), ``skipped`` (already written or given up),
``failed`` (no draw accepted within the attempts)."""


BuildCallback = Callable[[BuildEvent], None]

BACKENDS = ("local", "ray")
"""Where the pairs run: ``local`` (a process pool) or ``ray`` (Ray tasks)."""


@dataclass(frozen=True)
class BuildConfig:
    """What ``suite build`` builds.

    Attributes:
        suite: The suite.
        tools: The tools to build scenes for (a subset of ``suite.tools``).
        per_tool: Scenes per tool.
        seed: The suite seed.
        out: The folder the scene, verification and manifest files go to.
        jobs: Worker processes for the pairs (or the CPUs of a local Ray).
        max_attempts: Draws per scene before it is given up.
        backend: ``local`` (a process pool for the pairs) or ``ray`` (each pair a Ray task,
            :mod:`executive.lab.ray_pairs`).
    """

    suite: SuiteSpec
    tools: tuple[str, ...]
    per_tool: int
    seed: int
    out: Path
    jobs: int = 1
    max_attempts: int = 8
    backend: str = "local"

    def __post_init__(self) -> None:
        """Check counts and tools.

        Raises:
            ValueError: Naming the field.
        """
        unknown = [t for t in self.tools if t not in self.suite.tools]
        if unknown:
            raise ValueError(f"tools: unknown {', '.join(unknown)} "
                             f"(valid: {', '.join(self.suite.tools)})")  # fmt: skip
        for name in ("per_tool", "jobs", "max_attempts"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}: expected >= 1, got {getattr(self, name)}")
        if self.backend not in BACKENDS:
            raise ValueError(f"backend: expected one of {BACKENDS}, got {self.backend!r}")


def build_suite(config: BuildConfig, on_event: BuildCallback | None = None) -> SuiteManifest:
    """Build the suite's scenes into ``config.out`` and write its manifest.

    Scenes whose scenario and verification files both exist are skipped, so an interrupted
    build resumes. Each scene file is written only once its verification accepted it.

    Returns:
        The manifest (also written to ``manifest.json``).

    Raises:
        ExecutiveError: ``config.out`` holds another suite (or this one with another seed),
            refused before any work.
    """
    check_suite_folder(config.out, config.suite.name, config.seed)
    emit = on_event or (lambda event: None)
    config.out.mkdir(parents=True, exist_ok=True)
    write_build_stamp(config.out, config.suite.name, config.seed)
    started = time.perf_counter()
    entries: list[SceneEntry] = []
    with _pool(config) as pool:
        for tool in config.tools:
            for index in range(config.per_tool):
                entries.append(_build_scene(config, tool, index, pool, emit))
    manifest = SuiteManifest(
        tuple(entries),
        suite=config.suite.name,
        seed=config.seed,
        tools=config.tools,
        per_tool=config.per_tool,
        objects=config.suite.objects,
        seconds=round(time.perf_counter() - started, 3),
    ).counted()
    manifest.write(config.out / MANIFEST_FILE)
    (config.out / BUILD_STAMP).unlink(missing_ok=True)  # the manifest says it all now
    work = config.out / ".work"
    if work.is_dir() and not any(work.iterdir()):
        work.rmdir()
    return manifest


@contextmanager
def _pool(config: BuildConfig) -> Iterator[Executor | None]:
    """The build's pair pool: local processes, or Ray tasks (the ray extra) for ``ray``."""
    if config.backend == "ray":
        from toolsmith.executive.lab.ray_pairs import ray_pair_pool

        with ray_pair_pool(config.jobs) as ray_pool:
            yield ray_pool
        return
    with pair_pool(config.jobs) as pool:
        yield pool


def _build_scene(
    config: BuildConfig, tool: str, index: int, pool: Executor | None, emit: BuildCallback
) -> SceneEntry:
    """Draw, verify and write one scene (or skip it when written); return its manifest entry.

    A scene no draw was accepted for gets ``<name>.rejected.json`` (every draw's reason); a
    later build with no more attempts skips it, one with more draws the attempts after those.
    """
    name = scene_name(config.suite.name, tool, index)
    scene_file = config.out / f"{name}.json"
    check_file = config.out / f"{name}.verification.json"
    rejected_file = config.out / f"{name}.rejected.json"
    entry = SceneEntry(name, designated_tool(config.suite, tool, index), scene_file.name,
                       check_file.name, tool if config.suite.adapt else None)  # fmt: skip
    if scene_file.is_file() and check_file.is_file():
        previous = read_verification(check_file)
        emit(BuildEvent("skipped", name, "already written"))
        return _verified(entry, previous, resumed=True)
    rejections: list[str] = []
    excluded: set[str] = set()
    if rejected_file.is_file():
        earlier = read_rejected(rejected_file)
        rejections, excluded = list(earlier.rejections), set(earlier.excluded)
        if len(rejections) >= config.max_attempts:
            emit(BuildEvent("skipped", name, f"no draw accepted in {len(rejections)} attempts"))
            return dataclasses.replace(entry, attempts=len(rejections), resumed=True)
    started = time.perf_counter()
    work = config.out / ".work"
    work.mkdir(exist_ok=True)
    catalogue = load_catalogue()
    for attempt in range(config.max_attempts):
        if attempt < len(rejections):
            continue  # drawn and rejected by an earlier build
        scene = generate_scene(config.suite, tool, index, config.seed, attempt, catalogue,
                               frozenset(excluded))  # fmt: skip
        draft = work / f"{name}.json"
        write_json_atomic(draft, scenario_json(scene))
        try:
            verification = verify_scene(load_scenario(draft), draft, pool, _pair_events(name, emit))
        except ScenarioError as exc:
            # The props' seeded items (rake blocks, say) can land on a distractor placed clear
            # of them under the placement world's seed: a draw that does not build is redrawn.
            rejections.append(f"attempt {attempt}: does not build: {exc}")
            emit(BuildEvent("rejected", name, rejections[-1]))
            continue
        if verification.accepted:
            document = VerificationFile(
                verification,
                SETTLE_CHECK_S if verification.settled is not None else None,
                attempt,
                round(time.perf_counter() - started, 3),
                tuple(sorted(excluded)) if excluded else None,
            )
            write_verification(check_file, document)
            draft.replace(scene_file)
            rejected_file.unlink(missing_ok=True)  # an earlier build's record of its draws
            for stale in stale_files(config.out, name):
                stale.unlink(missing_ok=True)  # moved aside by `suite verify`
            emit(BuildEvent("scene", name, verification.reason))
            return _verified(entry, document, resumed=False)
        rejections.append(f"attempt {attempt}: {verification.reason}")
        emit(BuildEvent("rejected", name, rejections[-1]))
        if tool in EXCLUDE_RIVALS:
            excluded |= rival_distractors(verification)
    emit(BuildEvent("failed", name, f"no draw accepted in {config.max_attempts} attempts"))
    seconds = round(time.perf_counter() - started, 3)
    write_rejected(rejected_file, RejectedDraws(name, tuple(rejections), tuple(sorted(excluded))))
    (work / f"{name}.json").unlink(missing_ok=True)  # the last rejected draft
    return dataclasses.replace(entry, attempts=config.max_attempts, resumed=False,
                               scene_seconds=seconds)  # fmt: skip


def stale_files(folder: Path, name: str) -> tuple[Path, Path]:
    """Where ``suite verify --update`` moves a scene's scenario and verification files aside."""
    return folder / f"{name}.stale.json", folder / f"{name}.verification.stale.json"


def _pair_events(name: str, emit: BuildCallback) -> PairCallback:
    """Return a pair callback that reports each outcome of scene ``name`` as a ``pair`` event."""

    def on_pair(outcome: PairOutcome) -> None:
        detail = f"{outcome.action_part} on {outcome.handle}: {outcome.outcome}"
        emit(BuildEvent("pair", name, detail))

    return on_pair


def _verified(entry: SceneEntry, document: VerificationFile, resumed: bool) -> SceneEntry:
    """Return ``entry`` with the manifest's view of its verification file."""
    verification = document.verification
    seconds = round(verification.seconds, 3)
    return dataclasses.replace(
        entry,
        accepted=verification.accepted,
        truth=verification.designated,
        pairs_tried=len(verification.pairs),
        attempts=(document.attempt or 0) + 1,
        seconds=seconds,
        scene_seconds=document.scene_seconds if document.scene_seconds is not None else seconds,
        resumed=resumed,
    )
