"""``bench sim`` and the suite pairs on a two-node Ray cluster whose nodes share no working folder.

Both nodes run on this machine, each started by ``ray start`` from a folder of its own, with its
own Ray temp dir and its own ``TMPDIR``; the driver (this process) joins through ``RAY_ADDRESS``.
The second node imports toolsmith from a copy with no ``../shared`` beside it, and the scenes hold
a YCB object, whose mesh lives there: the driver must ship it.
The records must equal the local pool's, and every case must have run in a temporary folder
under its node's ``TMPDIR``, not in the suite, model or repository folders of the driver.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import pytest

from tests.executive.lab.test_bench_sim import _bench, _tiny_suite
from tests.executive.lab.test_ray_pairs import FOUR, tiny_hit_copies, without_seconds
from toolsmith.executive.lab.bench_sim import without_wall_clock
from toolsmith.executive.lab.ray_pairs import ray_pair_pool
from toolsmith.executive.lab.scene_verification import verify_scene

ray = pytest.importorskip("ray", reason="ray is not installed (the optional extra toolsmith[ray])")

REPO = Path(__file__).resolve().parents[3]
RAY = Path(sys.executable).with_name("ray")
START_WAIT_S = 120.0
"""How long a node may take to come up before the test fails (not a timed assertion)."""


def _free_port() -> int:
    """A local TCP port where nothing listens (bound, then released)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@dataclass
class Node:
    """One ``ray start --block`` process and the folders it owns."""

    process: subprocess.Popen[bytes]
    work: Path
    """Its ``TMPDIR``: where its workers' temporary folders go."""


def _installed_copy(root: Path) -> Path:
    """A copy of the package's sources under ``root`` with no ``../shared`` beside it.

    It stands for toolsmith installed on a machine without the project's shared disk: its
    ``worlds.foreign`` finds no YCB meshes of its own.
    """
    copy = root / "install" / "toolsmith-src"
    skip = shutil.ignore_patterns(".venv", ".git", "tests", "benchmarks", "docs", "__pycache__",
                                  "*.egg-info", "build", ".mypy_cache", ".ruff_cache")  # fmt: skip
    shutil.copytree(REPO, copy, symlinks=True, ignore=skip)
    assert not (copy.parent / "shared").exists()
    return copy


def _start_node(root: Path, *options: str, source: Path = REPO) -> Node:
    """Start a node in ``root/cwd``; ``root/ray`` is its Ray temp dir, ``root/work`` its TMPDIR.

    ``source`` is where the node imports toolsmith from (PYTHONPATH stands for it being
    installed there).
    """
    for sub in ("cwd", "work"):
        (root / sub).mkdir(parents=True)
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    env.update(TMPDIR=str(root / "work"), PYTHONPATH=str(source), RAY_USAGE_STATS_ENABLED="0")
    command = [str(RAY), "start", "--block", "--num-cpus", "1", "--node-ip-address", "127.0.0.1",
               "--temp-dir", str(root / "ray"), "--object-store-memory", str(100 * 2**20),
               "--dashboard-agent-listen-port", str(_free_port()), "--disable-usage-stats",
               *options]  # fmt: skip
    log = (root / "ray-start.log").open("wb")
    process = subprocess.Popen(command, cwd=root / "cwd", env=env, stdout=log,
                               stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip
    return Node(process, root / "work")


def _stop_node(node: Node) -> None:
    """Stop the node's processes: its process group, then any left with its TMPDIR."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(node.process.pid, signal.SIGTERM)
    with contextlib.suppress(subprocess.TimeoutExpired):
        node.process.wait(timeout=30)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(node.process.pid, signal.SIGKILL)  # whatever of its group is left
    for pid in _pids_with_env(f"TMPDIR={node.work}".encode()):
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.kill(pid, signal.SIGKILL)


def _pids_with_env(marker: bytes) -> list[int]:
    """The processes whose environment holds ``marker`` (this node's own TMPDIR)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        with contextlib.suppress(OSError):
            if marker in (entry / "environ").read_bytes().split(b"\0"):
                found.append(int(entry.name))
    return found


def _check_running(nodes: list[Node], deadline: float) -> None:
    """Fail with a node's ``ray start`` output when it exited, or when the wait is over."""
    for node in nodes:
        if node.process.poll() is not None:
            log = (node.work.parent / "ray-start.log").read_text(errors="replace")
            pytest.fail(f"ray start exited {node.process.returncode}: {log[-2000:]}")
    assert time.monotonic() < deadline, "the Ray nodes did not come up"


def _wait_for_nodes(address: str, nodes: list[Node]) -> None:
    """Return once all ``nodes`` are alive at ``address`` (fail after :data:`START_WAIT_S`)."""
    deadline = time.monotonic() + START_WAIT_S
    host, port = address.split(":")
    while True:
        with contextlib.suppress(OSError), socket.create_connection((host, int(port)), 1):
            break
        _check_running(nodes, deadline)
        time.sleep(1)
    ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
    try:
        while sum(n["Alive"] for n in ray.nodes()) < len(nodes):
            _check_running(nodes, deadline)
            time.sleep(1)
    finally:
        ray.shutdown()


@pytest.fixture(scope="module")
def cluster() -> Iterator[tuple[str, list[Node]]]:
    """A head and a second node, one CPU each; yields RAY_ADDRESS and the nodes."""
    if ray.is_initialized():
        pytest.skip("a Ray is already initialised in this process")
    # Short: Ray's socket paths under its temp dir must stay within 107 bytes.
    root = Path(tempfile.mkdtemp(prefix="tsray-"))
    port = _free_port()
    address = f"127.0.0.1:{port}"
    nodes: list[Node] = []
    try:
        nodes.append(_start_node(root / "head", "--head", "--port", str(port),
                                 "--include-dashboard=false", "--dashboard-port",
                                 str(_free_port())))  # fmt: skip
        _wait_for_nodes(address, nodes)
        # The second node has toolsmith but not ../shared: what it needs of it must be shipped.
        second = _installed_copy(root / "second")
        nodes.append(_start_node(root / "second", "--address", address, source=second))
        _wait_for_nodes(address, nodes)
        yield address, nodes
    finally:
        for node in reversed(nodes):
            _stop_node(node)
        shutil.rmtree(root, ignore_errors=True)


YCB_OBJECT: dict[str, Any] = {"name": "ycb_tennis_ball", "x": 0.32, "y": 0.26, "yaw_deg": 0.0}
"""A YCB object (its mesh in ``../shared``) added to the tiny scenes, away from the task."""


def _with_a_ycb_object(suite: Path) -> Path:
    """Add :data:`YCB_OBJECT` to every scene file of the tiny suite; return the suite."""
    if not (REPO.parent / "shared" / "data" / "meshes" / "ycb").is_dir():
        pytest.skip("../shared/data/meshes/ycb is absent (the YCB meshes the test ships)")
    for scene in sorted(suite.glob("tiny-hit-*.json")):
        data = json.loads(scene.read_text())
        data["objects"].append(YCB_OBJECT)
        scene.write_text(json.dumps(data))
    return suite


@pytest.mark.slow
def test_bench_sim_on_two_nodes_gives_the_local_records(
    cluster: tuple[str, list[Node]],
    fast_models: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture,
    capsys: pytest.CaptureFixture[str],
) -> None:
    address, nodes = cluster
    suite = _with_a_ycb_object(_tiny_suite(tmp_path / "tiny"))
    options = ("--config", "fs+h", "--budget", "3")
    local, shipped = tmp_path / "local.json", tmp_path / "ray.json"
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    # Ray puts the driver's working folder on its workers' sys.path: not the repository's.
    monkeypatch.chdir(tmp_path)
    assert _bench(suite, fast_models, local, *options, "--backend", "local") == 0
    monkeypatch.setenv("RAY_ADDRESS", address)
    caplog.set_level(logging.DEBUG, logger="toolsmith.executive.lab.ray_backend")
    assert _bench(suite, fast_models, shipped, *options, "--backend", "ray") == 0
    capsys.readouterr()
    local_data, ray_data = json.loads(local.read_text()), json.loads(shipped.read_text())
    assert ray_data["complete"] is True
    assert [without_wall_clock(c) for c in ray_data["cases"]] == [
        without_wall_clock(c) for c in local_data["cases"]
    ]
    ran = [cast(tuple[str, str, str, str, str], r.args) for r in caplog.records
           if str(r.msg).endswith("ran on node %s in %s, YCB meshes from %s")]  # fmt: skip
    assert sorted((case, config) for case, config, _, _, _ in ran) == [
        ("tiny-hit-00", "fs+h"), ("tiny-hit-01", "fs+h")]  # fmt: skip
    assert len({node for _, _, node, _, _ in ran}) == 2  # one case per node
    works = {node.work for node in nodes}
    for _, _, _, folder, ycb in ran:
        for path in (Path(folder), Path(ycb)):
            assert path.parent in works  # the worker's own TMPDIR (the YCB meshes it was sent)
            for driver_side in (REPO, REPO.parent / "shared", suite, fast_models, tmp_path):
                assert not path.is_relative_to(driver_side)
        assert not Path(folder).exists()  # removed once the case was done
    assert not ray.is_initialized()


@pytest.mark.slow
def test_the_pairs_verified_on_two_nodes_are_the_local_ones(
    cluster: tuple[str, list[Node]], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    address, _ = cluster
    monkeypatch.chdir(tmp_path)  # Ray puts the driver's working folder on its workers' sys.path
    if not (REPO.parent / "shared" / "data" / "meshes" / "ycb").is_dir():
        pytest.skip("../shared/data/meshes/ycb is absent (the YCB meshes the test ships)")
    ball = YCB_OBJECT["name"], (YCB_OBJECT["x"], YCB_OBJECT["y"])
    scene, files = tiny_hit_copies(tmp_path, {**FOUR, ball[0]: ball[1]})
    local = verify_scene(scene, files)
    monkeypatch.setenv("RAY_ADDRESS", address)
    with ray_pair_pool(1) as pool:
        shipped = verify_scene(scene, files, pool)
    assert shipped.accepted and shipped.reason == local.reason
    assert [without_seconds(p) for p in shipped.pairs] == [without_seconds(p) for p in local.pairs]
    assert [[t.copy for t in p.trials] for p in shipped.pairs] == [[0, 1, 2]] * len(local.pairs)
