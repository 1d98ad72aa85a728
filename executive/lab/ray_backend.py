"""The Ray backend of ``toolsmith bench sim``: every case a Ray task, records as tasks finish.

With ``RAY_ADDRESS`` set the cases run on that existing cluster (Ray's own default for
``ray.init``); otherwise a local Ray starts with ``--jobs`` CPUs and is shut down at the end.
A case runs :func:`executive.lab.bench_sim.run_case` with the same arguments as the local process
pool, so the records are the same (minus the wall-clock fields).
"""

from __future__ import annotations

import logging
import os
import socket
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.bench_sim import SuiteScene, run_case
from toolsmith.planner.case_record import CaseRecord

CONNECT_TIMEOUT_S = 3.0
"""How long to wait for the ``RAY_ADDRESS`` host to accept a connection before giving up."""


def run_all_ray(
    todo: list[tuple[SuiteScene, str]],
    models: Path,
    budget: int | None,
    jobs: int,
    escalate: bool = True,
) -> Iterator[CaseRecord]:
    """Yield each case's record as its Ray task finishes.

    Args:
        todo: The (scene, config) pairs to run.
        models: The ``toolsmith train`` folder of the perception models.
        budget: Failed attempts after which a case stops; None: no cap.
        jobs: CPUs of the local Ray started when ``RAY_ADDRESS`` is not set.
        escalate: Search the sensor-rejected pairs by shape once the trusted ones run out.

    Yields:
        The case records of :func:`executive.lab.bench_sim.run_case`, in finishing order.

    Raises:
        ExecutiveError: Ray is not installed, or ``RAY_ADDRESS`` cannot be reached.
    """
    if not todo:
        return
    ray = _import_ray()
    started_here = _init_ray(ray, jobs)
    try:
        remote_case = ray.remote(run_case)
        pending = [
            remote_case.remote(scene, config, models, budget, escalate) for scene, config in todo
        ]
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                yield ray.get(ready[0])
        finally:
            # Ctrl-C, a stop signal or an error (or the caller stopped): end the cases still out.
            for ref in pending:
                ray.cancel(ref, force=True)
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
        Whether this call initialised Ray in this process, so the caller shuts it down at the
        end (for ``RAY_ADDRESS`` that only disconnects; the cluster keeps running); False when
        Ray was already initialised here.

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
        ray.init(num_cpus=jobs, **quiet)
        return True
    _check_reachable(address)
    try:
        ray.init(address=address, **quiet)
    except (ConnectionError, RuntimeError, ValueError, TimeoutError) as exc:
        raise ExecutiveError(
            f"--backend ray: cannot connect to the Ray cluster at RAY_ADDRESS={address!r}: {exc}; "
            "start one (`ray start --head`) or unset RAY_ADDRESS for a local Ray"
        ) from None
    return True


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
