"""The Ray backend of ``toolsmith suite build``: the pair verifications as Ray tasks.

:class:`RayPairPool` is an :class:`~concurrent.futures.Executor` for
:func:`~toolsmith.executive.lab.scene_verification.verify_scene`, in place of the local process
pool: each :func:`~toolsmith.executive.lab.scene_verification.verify_pair` call becomes a Ray task
on the cluster at ``RAY_ADDRESS`` (else on a local Ray with ``--jobs`` CPUs). The draft scene
file a pair names is a path on the driver, so its bytes go into Ray's object store (once per
content, as do the YCB meshes of ``../shared``) and the task writes them into a fresh
:class:`tempfile.TemporaryDirectory` on its worker, under the same file name, and verifies the
pair there: no node needs the driver's disk.
A pair's outcome holds no path, and every pair runs in a fresh seeded world, so the outcomes, and
the suite, are the local pool's.

Cancelling a future cancels its task with force (an interrupted verification cancels the pairs
it still waits for); shutting the pool down cancels what is left and shuts down a Ray it started.
"""

from __future__ import annotations

import hashlib
import inspect
import tempfile
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import Executor, Future, InvalidStateError
from contextlib import ExitStack, contextmanager
from pathlib import Path
from types import ModuleType
from typing import Any

from toolsmith.executive.lab.ray_backend import (
    ShippedFiles,
    foreign_files,
    ray_session,
    use_shipped_foreign,
)
from toolsmith.executive.lab.scene_verification import PairOutcome, verify_pair


def verify_shipped_pair(
    file_name: str,
    scene_bytes: bytes,
    action_part: str,
    handle: str,
    tool: str | None,
    settle_s: float,
    copy: int = 0,
    foreign: Mapping[str, ShippedFiles] | None = None,
) -> PairOutcome:
    """Verify one pair of a scene (copy ``copy``) shipped as bytes (the body of the Ray task).

    ``foreign``: the foreign families' files (:func:`~toolsmith.executive.lab.ray_backend.
    foreign_files`), written once per worker process.
    """
    use_shipped_foreign(foreign or {})
    with tempfile.TemporaryDirectory(prefix="toolsmith-pair-") as work:
        file = Path(work) / file_name
        file.write_bytes(scene_bytes)
        return verify_pair(str(file), action_part, handle, tool, settle_s, copy)


class RayPairFuture(Future[PairOutcome]):
    """The future of one Ray pair task; :meth:`cancel` cancels the task itself."""

    def __init__(self, ray: ModuleType, ref: Any) -> None:
        super().__init__()
        self._ray, self._ref = ray, ref
        ref.future().add_done_callback(self._copy)

    @property
    def ref(self) -> Any:
        """The Ray task's object ref."""
        return self._ref

    def _copy(self, done: Future[PairOutcome]) -> None:
        """Take the Ray task's result (or error) unless this future was cancelled first."""
        try:
            if done.cancelled() or isinstance(
                done.exception(), self._ray.exceptions.TaskCancelledError
            ):
                super().cancel()
            elif done.exception() is not None:
                self.set_exception(done.exception())
            else:
                self.set_result(done.result())
        except InvalidStateError:
            pass  # cancelled here while the task finished: the cancellation stands

    def cancel(self) -> bool:
        """Cancel the task (force: a running one's worker is killed) and this future."""
        # This future is marked cancelled before the task is: Ray reports the cancellation on
        # its own thread, and that report must find the cancellation already standing.
        if not super().cancel():
            return False
        self._ray.cancel(self._ref, force=True)
        return True


class RayPairPool(Executor):
    """Runs :func:`verify_pair` calls (one pair in one copy's file) as Ray tasks."""

    def __init__(self, ray: ModuleType) -> None:
        self._ray = ray
        self._remote = ray.remote(verify_shipped_pair).options(scheduling_strategy="SPREAD")
        self._scene: tuple[str, Any] | None = None
        self._foreign = ray.put(foreign_files())
        self._futures: list[RayPairFuture] = []

    def submit(  # type: ignore[override]
        self, fn: Callable[..., PairOutcome], /, *args: Any, **kwargs: Any
    ) -> Future[PairOutcome]:
        """Start a Ray task verifying one pair; ``args`` and ``kwargs`` are :func:`verify_pair`'s.

        Raises:
            TypeError: ``fn`` is not :func:`verify_pair` (only its scene file is shipped), or
                the arguments do not fit it.
        """
        if fn is not verify_pair:
            raise TypeError(f"RayPairPool runs verify_pair only, not {fn!r}")
        call = inspect.signature(verify_pair).bind(*args, **kwargs)
        call.apply_defaults()
        given = call.arguments
        file = Path(given["scenario_file"])
        ref = self._remote.remote(file.name, self._scene_ref(file), given["action_part"],
                                  given["handle"], given["tool"], given["settle_s"],
                                  given["copy"], self._foreign)  # fmt: skip
        future = RayPairFuture(self._ray, ref)
        self._futures = [f for f in self._futures if not f.done()] + [future]
        return future

    def _scene_ref(self, file: Path) -> Any:
        """Return the object-store ref of the file's bytes, put once per content."""
        data = file.read_bytes()
        digest = hashlib.sha256(data).hexdigest()
        if self._scene is None or self._scene[0] != digest:
            # One draft at a time: the previous draw's bytes are freed once its tasks are done.
            self._scene = (digest, self._ray.put(data))
        return self._scene[1]

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Cancel every task not finished (force).

        ``wait`` and ``cancel_futures`` make no difference: the verifier waits for the pairs it
        needs, so no pair left is wanted.
        """
        for future in self._futures:
            future.cancel()
        self._futures = []


@contextmanager
def ray_pair_pool(jobs: int) -> Iterator[RayPairPool]:
    """A :class:`RayPairPool` on ``RAY_ADDRESS`` or a local Ray of ``jobs`` CPUs, for the block.

    Raises:
        ExecutiveError: Ray is not installed, or ``RAY_ADDRESS`` cannot be reached.
    """
    with ExitStack() as stack:
        ray = stack.enter_context(ray_session(jobs))
        yield stack.enter_context(RayPairPool(ray))
