"""The Ray backend of ``toolsmith bench sim``: every case a Ray task, records as tasks finish.

With ``RAY_ADDRESS`` set the cases run on that existing cluster (Ray's own default for
``ray.init``); otherwise a local Ray starts with ``--jobs`` CPUs and is shut down at the end.

Nothing on a worker reads a path of the driver, so the nodes need no shared disk (only
toolsmith installed, the same version): the perception models (the files the model folder's
manifest names, plus the manifest) and the YCB meshes of ``../shared`` (:func:`foreign_files`)
go into Ray's object store once, as dicts of file name to bytes, and each scene's scenario file
once as bytes. A task writes the scene into a fresh
:class:`tempfile.TemporaryDirectory` on its worker and runs
:func:`executive.lab.bench_sim.run_case` on it, so the records are the local pool's (minus the
wall-clock fields): a record names its scene by the suite's name for it, never by a file. The
models are written once per worker process (keyed by a digest of their bytes), so the
per-process model cache of ``run_case`` keeps working.

The object store rather than a ``runtime_env`` ``working_dir``: a working directory is packed,
uploaded and unpacked per job by Ray's agents (size-limited and with ``.gitignore`` rules of its
own), and ships whole folders; the object store ships exactly the bytes each task needs, works
the same on a local Ray as on a cluster, and needs nothing beyond ``ray.put``.

On an abort (Ctrl-C, or SIGTERM, which the CLI turns into one) the tasks still running or
waiting are cancelled (``ray.cancel(..., force=True)``) and a Ray started here is shut down.
"""

from __future__ import annotations

import hashlib
import logging
import os
import signal
import socket
import tempfile
import threading
from collections.abc import Generator, Iterator, Mapping, Sequence
from contextlib import closing, contextmanager
from pathlib import Path, PurePosixPath
from types import ModuleType
from typing import Any, NamedTuple

from toolsmith.executive.behaviours.base import DEFAULT_ROBUSTNESS, Robustness
from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.bench_sim import SuiteScene, run_case
from toolsmith.perception.model_folder import MANIFEST_FILE, read_model_folder
from toolsmith.planner.case_record import CaseRecord
from toolsmith.worlds.foreign import SHIPPED_FAMILIES, family_folder, use_shipped_family

logger = logging.getLogger(__name__)

CONNECT_TIMEOUT_S = 3.0
"""How long to wait for the ``RAY_ADDRESS`` host to accept a connection before giving up."""

WAIT_POLL_S = 1.0
"""Longest single ``ray.wait``, s, so that a signal is handled between waits."""


class ShippedFiles(NamedTuple):
    """Files sent to the workers as bytes.

    Attributes:
        digest: SHA-256 of the names and contents (which copy a worker already holds).
        files: File name (relative, ``/``-separated) to its bytes.
    """

    digest: str
    files: dict[str, bytes]


class ShippedScene(NamedTuple):
    """A suite scene as a worker gets it: the manifest's data, the file name, no driver path.

    Attributes:
        name: The scenario's name (the case name).
        tool: The tool its task needs.
        truth: The physics-verified construction ``(action_part, handle)``, or None.
        file_name: The scenario file's name (messages about the file name it as locally).
        working: The scene's working constructions (the oracle's table).
        memo: The memo baseline's table.
        base: The suite scene a copy's case copies.
    """

    name: str
    tool: str
    truth: tuple[str, str] | None
    file_name: str
    working: tuple[tuple[str, str, str, float], ...] = ()
    memo: tuple[tuple[tuple[str, str, str], float], ...] = ()
    base: str = ""


class WorkerRun(NamedTuple):
    """A case's record with where it ran.

    Attributes:
        record: The case record.
        node: The Ray node's id.
        folder: The temporary working folder the scene was written to (gone by now).
        ycb: The folder the worker read the YCB meshes from.
    """

    record: CaseRecord
    node: str
    folder: str
    ycb: str = ""


def shipped(files: Mapping[str, bytes]) -> ShippedFiles:
    """Return ``files`` with the digest of their names and contents."""
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    return ShippedFiles(digest.hexdigest(), dict(files))


def model_files(models: Path) -> ShippedFiles:
    """Return the files of a ``toolsmith train`` folder that loading it reads.

    Those are the manifest and the shape and material models it names.

    Raises:
        PerceptionError: The folder, its manifest or a named model is missing.
    """
    found = read_model_folder(models)
    paths = (models / MANIFEST_FILE, found.shape_file, found.material_file)
    return shipped({path.relative_to(models).as_posix(): path.read_bytes() for path in paths})


def materialise(folder: Path, files: Mapping[str, bytes]) -> None:
    """Write ``files`` (relative names) under ``folder``.

    Raises:
        ValueError: A name is absolute or leaves the folder.
    """
    for name, data in files.items():
        relative = PurePosixPath(name)
        if relative.is_absolute() or ".." in relative.parts or not relative.parts:
            raise ValueError(f"shipped file {name!r}: expected a relative name inside the folder")
        path = folder.joinpath(*relative.parts)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)


def foreign_files() -> dict[str, ShippedFiles]:
    """Return the files of each foreign family that lives outside the package, when present here.

    Those are the YCB meshes in ``../shared/data/meshes/ycb`` (:data:`worlds.foreign.
    SHIPPED_FAMILIES`): a worker on another machine has toolsmith installed, and so the pybullet
    wheel's meshes, but not the project's shared disk. A family absent here is not shipped (a
    suite that needs it is refused before it runs).
    """
    found = {}
    for family in SHIPPED_FAMILIES:
        folder = family_folder(family)
        if folder.is_dir():
            paths = sorted(p for p in folder.rglob("*") if p.is_file())
            files = {p.relative_to(folder).as_posix(): p.read_bytes() for p in paths}
            found[family] = shipped(files)
    return found


_worker_folders: dict[str, tuple[str, tempfile.TemporaryDirectory[str]]] = {}
"""Per worker process: what kind of files (``models``, a foreign family) -> the digest of the
copy written from the shipped bytes and its folder (one copy of each kind is kept)."""


def _worker_folder(kind: str, files: ShippedFiles) -> Path:
    """Return this worker's folder holding ``files`` of ``kind``, writing it the first time."""
    held = _worker_folders.get(kind)
    if held is None or held[0] != files.digest:
        if held is not None:
            held[1].cleanup()
        folder = tempfile.TemporaryDirectory(prefix=f"toolsmith-{kind}-")
        materialise(Path(folder.name), files.files)
        held = _worker_folders[kind] = (files.digest, folder)
    return Path(held[1].name)


def use_shipped_foreign(foreign: Mapping[str, ShippedFiles]) -> None:
    """Make this worker read each shipped foreign family from its written copy."""
    for family, files in foreign.items():
        use_shipped_family(family, _worker_folder(family, files))


def run_shipped_case(
    scene: ShippedScene,
    scene_bytes: bytes,
    config_name: str,
    models: ShippedFiles,
    budget: int | None,
    escalate: bool,
    robustness: Robustness = DEFAULT_ROBUSTNESS,
    foreign: Mapping[str, ShippedFiles] | None = None,
) -> WorkerRun:
    """Run one case on a worker from shipped bytes (the body of the Ray task).

    The scene is written into a fresh temporary folder, removed when the case is done; the
    models and the foreign families' files (:func:`foreign_files`) into folders of this worker
    process, once per content.
    """
    import ray

    use_shipped_foreign(foreign or {})
    with tempfile.TemporaryDirectory(prefix="toolsmith-case-") as work:
        file = Path(work) / scene.file_name
        file.write_bytes(scene_bytes)
        suite_scene = SuiteScene(scene.name, scene.tool, file, scene.truth, scene.working,
                                 scene.memo, scene.base)  # fmt: skip
        record = run_case(suite_scene, config_name, _worker_folder("models", models), budget,
                          escalate, robustness)  # fmt: skip
    return WorkerRun(record, ray.get_runtime_context().get_node_id(), work,
                     str(family_folder("ycb")))  # fmt: skip


def run_all_ray(
    todo: list[tuple[SuiteScene, str]],
    models: Path,
    budget: int | None,
    jobs: int,
    escalate: bool = True,
    robustness: Robustness = DEFAULT_ROBUSTNESS,
) -> Generator[CaseRecord, None, None]:
    """Yield each case's record as its Ray task finishes.

    Args:
        todo: The (scene, config) pairs to run.
        models: The ``toolsmith train`` folder of the perception models.
        budget: Failed attempts after which a case stops; None: no cap.
        jobs: CPUs of the local Ray started when ``RAY_ADDRESS`` is not set.
        escalate: Search the sensor-rejected pairs by shape once the trusted ones run out.
        robustness: The recoveries after execution failures and the told positions' jitter.

    Yields:
        The case records of :func:`executive.lab.bench_sim.run_case`, in finishing order.

    Raises:
        ExecutiveError: Ray is not installed, or ``RAY_ADDRESS`` cannot be reached.
        PerceptionError: The model folder is incomplete.
    """
    if not todo:
        return
    shipped_models = model_files(models)
    with ray_session(jobs) as ray:
        models_ref = ray.put(shipped_models)
        foreign_ref = ray.put(foreign_files())
        scene_refs = {s.file: ray.put(s.file.read_bytes()) for s in {s for s, _ in todo}}
        remote_case = ray.remote(run_shipped_case).options(scheduling_strategy="SPREAD")
        pending = []
        for scene, config in todo:
            shipped_scene = ShippedScene(scene.name, scene.tool, scene.truth, scene.file.name,
                                         scene.working, scene.memo, scene.base)  # fmt: skip
            pending.append(remote_case.remote(shipped_scene, scene_refs[scene.file], config,
                                              models_ref, budget, escalate,
                                              robustness, foreign_ref))  # fmt: skip
        with closing(as_finished(ray, pending)) as runs:
            for run in runs:
                logger.debug("%s %s ran on node %s in %s, YCB meshes from %s", run.record.case,
                             run.record.config, run.node, run.folder, run.ycb)  # fmt: skip
                yield run.record


def as_finished(ray: ModuleType, pending: Sequence[Any]) -> Generator[Any, None, None]:
    """Yield the values of the Ray ``pending`` refs as they finish; cancel the rest on exit.

    Whatever ends the iteration early (an exception here, KeyboardInterrupt in a wait, or the
    caller closing the generator) cancels, with force, every task not yet finished.
    """
    left = list(pending)
    try:
        while left:
            ready, left = ray.wait(left, num_returns=1, timeout=WAIT_POLL_S)
            if ready:
                yield ray.get(ready[0])
    finally:
        cancel(ray, left)


def cancel(ray: ModuleType, refs: Sequence[Any]) -> None:
    """Cancel the tasks of ``refs`` (force: a running one's worker is killed)."""
    if refs:
        logger.info("cancelling %d Ray tasks", len(refs))
    for ref in refs:
        ray.cancel(ref, force=True)


@contextmanager
def ray_session(jobs: int) -> Iterator[ModuleType]:
    """Connect to ``RAY_ADDRESS`` (or start a local Ray with ``jobs`` CPUs) for the block.

    A Ray initialised here is shut down at the end (for ``RAY_ADDRESS`` that only disconnects;
    the cluster keeps running); one already initialised in this process is left as it is.

    Yields:
        The ``ray`` module.

    Raises:
        ExecutiveError: Ray is not installed, or ``RAY_ADDRESS`` cannot be reached.
    """
    ray = _import_ray()
    started_here = _init_ray(ray, jobs)
    try:
        yield ray
    finally:
        if started_here:
            ray.shutdown()


def _import_ray() -> ModuleType:
    """Return the ``ray`` module.

    Raises:
        ExecutiveError: Ray is not installed.
    """
    try:
        import ray
    except ImportError as exc:
        raise ExecutiveError(
            f"--backend ray: cannot import ray ({exc}); install it with "
            "`pip install 'toolsmith[ray]'`, or use --backend local"
        ) from None
    return ray


def _init_ray(ray: ModuleType, jobs: int) -> bool:
    """Connect to ``RAY_ADDRESS`` or start a local Ray with ``jobs`` CPUs.

    Returns:
        Whether this call initialised Ray in this process; False when Ray was already
        initialised here.

    Raises:
        ExecutiveError: ``RAY_ADDRESS`` is set but nothing answers there.
    """
    if ray.is_initialized():
        return False
    quiet: dict[str, Any] = {
        "log_to_driver": False,
        "include_dashboard": False,
        "logging_level": logging.WARNING,
    }
    address = os.environ.get("RAY_ADDRESS", "").strip()
    if not address:
        with _sigterm_kept():
            ray.init(num_cpus=jobs, **quiet)
        return True
    _check_reachable(address)
    try:
        with _sigterm_kept():
            ray.init(address=address, **quiet)
    except (ConnectionError, RuntimeError, ValueError, TimeoutError) as exc:
        raise ExecutiveError(
            f"--backend ray: cannot connect to the Ray cluster at RAY_ADDRESS={address!r}: {exc}; "
            "start one (`ray start --head`) or unset RAY_ADDRESS for a local Ray"
        ) from None
    return True


@contextmanager
def _sigterm_kept() -> Iterator[None]:
    """Put back the SIGTERM handler that ``ray.init`` replaces.

    ``ray.init`` sets one that calls ``sys.exit(15)``, which would skip the CLI's stop (a
    SIGTERM is a Ctrl-C there: the tasks cancelled, exit 143 with one line). Only the main
    thread has handlers to keep.
    """
    main = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGTERM) if main else None
    try:
        yield
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _check_reachable(address: str) -> None:
    """Fail fast when ``address`` names a host and port where nothing listens.

    ``ray.init`` keeps retrying an unreachable address for a long time, so a short TCP
    connect comes first. ``auto`` and addresses without a port are left to Ray.

    Raises:
        ExecutiveError: The connection is refused or times out.
    """
    host_port = address.removeprefix("ray://")
    host, sep, port = host_port.rpartition(":")
    if not sep or not port.isdigit():
        return
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        raise ExecutiveError(
            f"--backend ray: nothing answers at RAY_ADDRESS={address!r} ({exc}); "
            "start a cluster there (`ray start --head`) or unset RAY_ADDRESS for a local Ray"
        ) from None
