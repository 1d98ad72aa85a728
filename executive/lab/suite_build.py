"""Suite builds: draw scenes, find each one's truth by physics, write the manifest.

Each scene of a suite is drawn (:func:`worlds.suites.generate_scene`), copied
:data:`worlds.suites.COPIES` times with every object perturbed
(:func:`worlds.suites.perturbed_copy`), and verified
(:func:`~toolsmith.executive.lab.scene_verification.verify_scene`): every attachable pair as every
tool of the task, in every copy. A scene is kept when at least one pair works; a draw where
none does is redrawn (a bounded number of seeded attempts, every rejection recorded), never one
because a rival works. Before the first scene, the build records what its truth depends on
(:func:`~toolsmith.executive.lab.frozen_parameters.frozen_parameters`) and a resumed build refuses
to go on when any of it changed. The accepted scene's scenario, copies and verification files and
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

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.frozen_parameters import (
    PARAMETERS_FILE,
    check_parameters,
    frozen_parameters,
    write_parameters,
)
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
    PairCallback,
    PairOutcome,
    pair_pool,
    verify_scene,
)
from toolsmith.executive.lab.suite_manifest import (
    BUILD_STAMP,
    MANIFEST_FILE,
    SceneEntry,
    SceneObject,
    SuiteManifest,
    WorkingPair,
    check_suite_folder,
    write_build_stamp,
)
from toolsmith.worlds.catalogue import Catalogue, load_catalogue
from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.scenario import Scenario, load_scenario
from toolsmith.worlds.suites import (
    COPIES,
    SuiteSpec,
    attachable_pairs,
    generate_scene,
    perturbed_copy,
    scenario_json,
    scene_name,
)

BuildEvent = SceneEvent
"""Progress of a suite build; kinds: ``pair`` (a trial ran), ``rejected`` (a drawn scene was
redrawn: no pair works), ``scene`` (a scene accepted and written), ``skipped`` (already written
or given up), ``failed`` (no draw accepted within the attempts)."""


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
    max_attempts: int = 60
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
        ExecutiveError: ``config.out`` holds another suite (or this one with another seed), a
            manifest with scenes this build would drop, or verified scenes whose parameters
            were never recorded;
            refused before any work.
    """
    check_build_folder(config)
    parameters = frozen_parameters()
    emit = on_event or (lambda event: None)
    config.out.mkdir(parents=True, exist_ok=True)
    write_build_stamp(config.out, config.suite.name, config.seed)
    if not (config.out / "parameters.json").is_file():
        write_parameters(config.out, parameters)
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


def check_build_folder(config: BuildConfig) -> None:
    """Refuse, before any work, an output folder the build must not write into.

    Raises:
        ExecutiveError: The folder holds another suite (or this one with another seed), a
            manifest with scenes this build would drop, verified scenes whose parameters were
            never recorded, or scenes built under other parameters.
    """
    check_suite_folder(config.out, config.suite.name, config.seed)
    _check_nothing_dropped(config)
    _check_parameters_recorded(config.out)
    check_parameters(config.out, frozen_parameters())


def _check_nothing_dropped(config: BuildConfig) -> None:
    """Refuse a build whose manifest would leave out scenes the folder's manifest lists.

    A build writes its manifest from ``--tools`` and ``--per-tool`` alone, so a smaller build
    into a folder of the same suite would drop the other scenes from ``bench sim``.

    Raises:
        ExecutiveError: One line naming how many scenes would drop out and the build that
            keeps them.
    """
    path = config.out / MANIFEST_FILE
    if not path.is_file():
        return
    held = SuiteManifest.read(path)
    planned = {
        scene_name(config.suite.name, tool, index)
        for tool in config.tools
        for index in range(config.per_tool)
    }
    dropped = [entry.scenario for entry in held.scenes if entry.scenario not in planned]
    if not dropped:
        return
    keeps = "build the tools and scene counts it lists"
    if held.tools is not None and held.per_tool is not None:
        keeps = f"build with --tools {','.join(held.tools)} --per-tool {held.per_tool}"
    raise ExecutiveError(
        f"--out: {config.out} holds {len(held.scenes)} scenes of suite {held.name_or(config.out)}"
        f" and this build (--tools {','.join(config.tools)} --per-tool {config.per_tool}) would "
        f"drop {len(dropped)} of them from its manifest (first {dropped[0]}); {keeps}, or give "
        "another --out folder"
    )


def _check_parameters_recorded(folder: Path) -> None:
    """Refuse to build into a folder holding scenes but no record of their parameters.

    Writing this code's ``parameters.json`` there would claim that code built them (a retired
    suite predates the record).

    Raises:
        ExecutiveError: One line naming the folder and what to do instead.
    """
    if (folder / PARAMETERS_FILE).is_file() or not folder.is_dir():
        return
    if any(folder.glob("*.verification.json")):
        raise ExecutiveError(
            f"--out: {folder} holds verified scenes but no {PARAMETERS_FILE}, so nothing says "
            "which code built them; verify them under this code first (toolsmith suite verify "
            f"{folder} --update --new-parameters) or give another --out folder"
        )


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


def copy_names(name: str, copies: int = COPIES) -> tuple[str, ...]:
    """Return the file names of a scene's perturbed copies."""
    return tuple(f"{name}.copy{k}.json" for k in range(copies))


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
    copies = copy_names(name)
    entry = SceneEntry(name, tool, scene_file.name, check_file.name,
                       tool if config.suite.adapt else None)  # fmt: skip
    catalogue = load_catalogue()
    if scene_file.is_file() and check_file.is_file():
        previous = read_verification(check_file)
        emit(BuildEvent("skipped", name, "already written"))
        return _verified(entry, previous, _objects(catalogue, scene_file), True)
    rejections: list[str] = []
    if rejected_file.is_file():
        rejections = list(read_rejected(rejected_file).rejections)
        if len(rejections) >= config.max_attempts:
            emit(BuildEvent("skipped", name, f"no draw accepted in {len(rejections)} attempts"))
            return dataclasses.replace(entry, attempts=len(rejections), resumed=True)
    started = time.perf_counter()
    work = config.out / ".work"
    work.mkdir(exist_ok=True)
    for attempt in range(config.max_attempts):
        if attempt < len(rejections):
            continue  # drawn and rejected by an earlier build
        try:
            scene = generate_scene(config.suite, tool, index, config.seed, attempt, catalogue)
            drafts = _write_drafts(work, name, scene, copies)
        except ScenarioError as exc:
            rejections.append(f"attempt {attempt}: does not build: {exc}")
            _save_rejections(rejected_file, name, rejections)
            emit(BuildEvent("rejected", name, rejections[-1]))
            continue
        verification = None
        if not attachable_pairs(scene.object_names, catalogue):
            rejections.append(f"attempt {attempt}: no pair the rules let attach")
        else:
            try:
                verification = verify_scene(scene, drafts[1:], pool, _pair_events(name, emit))
            except ScenarioError as exc:  # a copy that does not build in a worker
                rejections.append(f"attempt {attempt}: does not build: {exc}")
            else:
                if not verification.accepted:
                    rejections.append(f"attempt {attempt}: {verification.reason}")
        if verification is not None and verification.accepted:
            document = VerificationFile(verification, None, attempt,
                                        round(time.perf_counter() - started, 3),
                                        rejections=tuple(rejections))  # fmt: skip
            write_verification(check_file, document)
            for draft in drafts[1:]:
                draft.replace(config.out / draft.name)
            drafts[0].replace(scene_file)
            rejected_file.unlink(missing_ok=True)  # an earlier build's record of its draws
            for stale in stale_files(config.out, name):
                stale.unlink(missing_ok=True)  # moved aside by `suite verify`
            emit(BuildEvent("scene", name, verification.reason))
            return _verified(entry, document, _objects(catalogue, scene_file), False)
        _save_rejections(rejected_file, name, rejections)  # saved first: a resume draws on
        emit(BuildEvent("rejected", name, rejections[-1]))
    emit(BuildEvent("failed", name, f"no draw accepted in {config.max_attempts} attempts"))
    seconds = round(time.perf_counter() - started, 3)
    for leftover in (work / f"{name}.json", *(work / c for c in copies)):
        leftover.unlink(missing_ok=True)  # the last rejected draft
    return dataclasses.replace(entry, attempts=config.max_attempts, resumed=False,
                               scene_seconds=seconds)  # fmt: skip


def _write_drafts(work: Path, name: str, scene: Scenario, copies: tuple[str, ...]) -> list[Path]:
    """Write the drawn scene and its perturbed copies into ``work``; return their paths.

    Raises:
        ScenarioError: A copy that finds no clear draw.
    """
    paths = [work / f"{name}.json"]
    write_json_atomic(paths[0], scenario_json(scene))
    for k, copy_name in enumerate(copies):
        path = work / copy_name
        write_json_atomic(path, scenario_json(perturbed_copy(scene, k)))
        paths.append(path)
    return paths


def _save_rejections(path: Path, name: str, rejections: list[str]) -> None:
    """Record the draws rejected so far, so that a resumed build draws the next one."""
    write_rejected(path, RejectedDraws(name, tuple(rejections)))


def _objects(catalogue: Catalogue, scene_file: Path) -> tuple[SceneObject, ...]:
    """Return the scene's objects with their families, in scenario order."""
    names = load_scenario(scene_file).object_names
    return tuple(SceneObject(n, catalogue.spec(n).family) for n in names)


def stale_files(folder: Path, name: str) -> tuple[Path, Path]:
    """Where ``suite verify --update`` moves a scene's scenario and verification files aside."""
    return folder / f"{name}.stale.json", folder / f"{name}.verification.stale.json"


def _pair_events(name: str, emit: BuildCallback) -> PairCallback:
    """Return a pair callback that reports each outcome of scene ``name`` as a ``pair`` event."""

    def on_pair(outcome: PairOutcome) -> None:
        detail = f"{outcome.action_part} on {outcome.handle}: {outcome.outcome}"
        emit(BuildEvent("pair", name, detail))

    return on_pair


def _verified(
    entry: SceneEntry, document: VerificationFile, objects: tuple[SceneObject, ...], resumed: bool
) -> SceneEntry:
    """Return ``entry`` with the manifest's view of its verification file."""
    verification = document.verification
    seconds = round(verification.seconds, 3)
    working = tuple(
        WorkingPair(str(c.tool), c.action_part, c.handle, round(p.success_rate, 4))
        for p in verification.working
        for c in (p.construction,)
    )
    return dataclasses.replace(
        entry,
        accepted=verification.accepted,
        objects=objects,
        working_pairs=working,
        copies=verification.copies,
        pairs_tried=len(verification.pairs),
        attempts=(document.attempt or 0) + 1,
        seconds=seconds,
        scene_seconds=document.scene_seconds if document.scene_seconds is not None else seconds,
        resumed=resumed,
    )
