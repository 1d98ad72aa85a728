"""Collision-free joint-space paths: the straight segment when free, else seeded RRT-Connect."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from toolsmith.manipulation.collision import DEFAULT_STEP_RAD, CollisionChecker

logger = logging.getLogger(__name__)

Path = list[NDArray[np.float64]]
"""Joint-space waypoints, each (7,) rad; consecutive waypoints are joined by straight segments."""


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of :func:`plan_joint_path`.

    Attributes:
        step_rad: collision-check resolution along segments, rad per joint.
        extend_rad: longest RRT edge (Euclidean joint-space norm), rad.
        max_iterations: RRT-Connect iterations before giving up.
        max_time_s: wall-clock budget. Results are deterministic for a seed as long as the
            iteration limit, not this one, ends a failing search.
        shortcut_iterations: random shortcut attempts on the found path.
    """

    step_rad: float = DEFAULT_STEP_RAD
    extend_rad: float = 0.4
    max_iterations: int = 2000
    max_time_s: float = 20.0
    shortcut_iterations: int = 80

    def __post_init__(self) -> None:
        """Check that every setting is positive."""
        for name in ("step_rad", "extend_rad", "max_iterations", "max_time_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"PlannerConfig.{name} must be > 0, got {getattr(self, name)}")
        if self.shortcut_iterations < 0:
            raise ValueError("PlannerConfig.shortcut_iterations must be >= 0")


def plan_joint_path(
    checker: CollisionChecker,
    q_start: NDArray[np.float64],
    q_goal: NDArray[np.float64],
    seed: int,
    config: PlannerConfig | None = None,
) -> Path | None:
    """Return a collision-free path from ``q_start`` to ``q_goal``, or None.

    Every segment of the returned path passes ``checker.path_is_free`` at ``config.step_rad``.

    Args:
        checker: decides which configurations are free.
        q_start: start configuration (7,) rad.
        q_goal: goal configuration (7,) rad.
        seed: seed of the numpy Generator that drives sampling and shortcutting.
        config: planner settings.

    Returns:
        Waypoints from start to goal, or None when either end collides, lies outside the joint
        limits, or the search runs out of iterations or time.
    """
    cfg = config or PlannerConfig()
    start = np.asarray(q_start, dtype=np.float64)
    goal = np.asarray(q_goal, dtype=np.float64)
    arm = checker.arm
    for name, q in (("start", start), ("goal", goal)):
        if not arm.within_limits(q, tol=1e-6):
            logger.info("plan_joint_path: %s outside the joint limits", name)
            return None
        if not checker.is_free(q):
            logger.info("plan_joint_path: %s configuration collides", name)
            return None
    if checker.path_is_free(start, goal, cfg.step_rad):
        return [start, goal]
    rng = np.random.default_rng(seed)
    path = _rrt_connect(checker, start, goal, rng, cfg)
    if path is None:
        return None
    return _shortcut(checker, path, rng, cfg)


class _Tree:
    """A growing RRT: node array plus parent links."""

    def __init__(self, root: NDArray[np.float64]) -> None:
        self.nodes = np.empty((256, root.shape[0]))
        self.nodes[0] = root
        self.parents = [-1]

    def nearest(self, q: NDArray[np.float64]) -> int:
        count = len(self.parents)
        return int(np.argmin(np.sum((self.nodes[:count] - q) ** 2, axis=1)))

    def add(self, q: NDArray[np.float64], parent: int) -> int:
        index = len(self.parents)
        if index == self.nodes.shape[0]:
            self.nodes = np.concatenate([self.nodes, np.empty_like(self.nodes)])
        self.nodes[index] = q
        self.parents.append(parent)
        return index

    def branch(self, index: int) -> Path:
        """Nodes from the root to ``index``."""
        out = []
        while index != -1:
            out.append(self.nodes[index].copy())
            index = self.parents[index]
        return out[::-1]


def _extend(
    checker: CollisionChecker, tree: _Tree, target: NDArray[np.float64], cfg: PlannerConfig
) -> tuple[int, bool]:
    """Grow ``tree`` one edge toward ``target``; return (new node or -1, reached target)."""
    near = tree.nearest(target)
    q_near = tree.nodes[near]
    delta = target - q_near
    distance = float(np.linalg.norm(delta))
    reached = distance <= cfg.extend_rad
    q_new = target if reached else q_near + delta * (cfg.extend_rad / distance)
    if not checker.path_is_free(q_near, q_new, cfg.step_rad):
        return -1, False
    return tree.add(q_new, near), reached


def _connect(
    checker: CollisionChecker, tree: _Tree, target: NDArray[np.float64], cfg: PlannerConfig
) -> int:
    """Extend ``tree`` toward ``target`` until it is reached (node index) or blocked (-1)."""
    while True:
        index, reached = _extend(checker, tree, target, cfg)
        if index == -1 or reached:
            return index


def _rrt_connect(
    checker: CollisionChecker,
    start: NDArray[np.float64],
    goal: NDArray[np.float64],
    rng: np.random.Generator,
    cfg: PlannerConfig,
) -> Path | None:
    """Bidirectional RRT with greedy connection (Kuffner and LaValle, 2000)."""
    tree_a, tree_b = _Tree(start), _Tree(goal)
    a_is_start = True
    lower, upper = checker.arm.lower_limits, checker.arm.upper_limits
    deadline = time.monotonic() + cfg.max_time_s
    for _ in range(cfg.max_iterations):
        if time.monotonic() > deadline:
            logger.info("RRT-Connect: time limit of %.1f s reached", cfg.max_time_s)
            return None
        sample = rng.uniform(lower, upper)
        new, _ = _extend(checker, tree_a, sample, cfg)
        if new != -1:
            joined = _connect(checker, tree_b, tree_a.nodes[new], cfg)
            if joined != -1:
                first, second = tree_a.branch(new), tree_b.branch(joined)
                path = first + second[::-1][1:]
                return path if a_is_start else path[::-1]
        tree_a, tree_b = tree_b, tree_a
        a_is_start = not a_is_start
    logger.info("RRT-Connect: no path after %d iterations", cfg.max_iterations)
    return None


def _shortcut(
    checker: CollisionChecker, path: Path, rng: np.random.Generator, cfg: PlannerConfig
) -> Path:
    """Replace random sub-paths by straight segments where those are free."""
    out = list(path)
    for _ in range(cfg.shortcut_iterations):
        if len(out) <= 2:
            break
        i, j = sorted(int(k) for k in rng.choice(len(out), size=2, replace=False))
        if j - i > 1 and checker.path_is_free(out[i], out[j], cfg.step_rad):
            out = out[: i + 1] + out[j:]
    return out
