"""Synthetic partial point clouds of generated parts, rendered like the project's RGB-D camera.

Each shape of :mod:`perception.shape.generator` is spawned (``worlds.bodies.spawn_object``) on
a table in a headless PyBullet client and seen from ``views_per_shape`` random viewpoints
(azimuth, elevation and distance drawn per view) by a :class:`worlds.camera.RGBDCamera` with
the project camera's focal length and the :class:`worlds.depth_noise.DepthNoise` model. Only a
window around the part is rendered: the pixels are those of the full camera, fewer of them.

The object's pixels are found from the known geometry, which only data generation may use: a
pixel belongs to the part when its noise-free depth is in front of the table plane. Its noisy
depth is back-projected to world points, so each cloud is the partial, noisy view a real scan
would be. Clouds are then centred on their centroid (m, world axes, z up), subsampled to at
most ``max_points`` and stored as float32.

Everything is a function of the seed: shape ``i``'s views use their own generator seeded from
``(seed, i)``, so the data do not depend on the number of worker processes.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.shape.generator import GeneratedShape, generate_shapes
from toolsmith.perception.shape.labels import OUTPUTS
from toolsmith.perception.shape.variants import VARIANTS
from toolsmith.worlds.bodies import object_aabb, resting_pose, spawn_object
from toolsmith.worlds.camera import (
    CameraFrame,
    CameraIntrinsics,
    RGBDCamera,
    depth_to_points,
    look_at,
)
from toolsmith.worlds.depth_noise import DepthNoise
from toolsmith.worlds.files import write_atomic
from toolsmith.worlds.worker_pool import worker_pool

DATA_VERSION = "toolsmith-shape-data/1"
"""Version of the generation procedure; bump it when shapes, labels or rendering change."""

ProgressCallback = Callable[[str, int, int], None]
"""Called as ``progress(stage, done, total)``; library code reports progress only this way."""

_TABLE_HALF_M = 0.8
"""Half side of the square table the parts stand on (m); its top is the plane z = 0."""


@dataclass(frozen=True)
class DatasetConfig:
    """How many shapes and views to render, and how.

    Attributes:
        per_variant: Shapes drawn per variant.
        views_per_shape: Viewpoints per shape.
        variants: Which variants (default all of ``shape_variants.VARIANTS``).
        max_points: Clouds with more points are subsampled to this many.
        min_points: Views with fewer points (a part seen edge-on) are dropped.
        distance_range_m: Camera distance to the part's centre (m), uniform.
        elevation_range_deg: Camera elevation above the table (degrees), uniform.
        depth_noise: The depth noise model.
        focal_px: Focal length in pixels; default that of ``CameraIntrinsics()``.
        workers: Processes rendering in parallel (1: in this process).
    """

    per_variant: int = 40
    views_per_shape: int = 6
    variants: tuple[str, ...] | None = None
    max_points: int = 2048
    min_points: int = 24
    distance_range_m: tuple[float, float] = (0.7, 1.3)
    elevation_range_deg: tuple[float, float] = (25.0, 80.0)
    depth_noise: DepthNoise = field(default_factory=DepthNoise)
    focal_px: float = CameraIntrinsics().fx
    workers: int = 1

    def __post_init__(self) -> None:
        """Validate the sizes and ranges.

        Raises:
            PerceptionError: Naming the bad field.
        """
        for name in ("per_variant", "views_per_shape", "min_points", "workers"):
            if getattr(self, name) < 1:
                raise PerceptionError(
                    f"DatasetConfig: {name}: expected >= 1, got {getattr(self, name)}"
                )
        if self.max_points < self.min_points:
            raise PerceptionError(
                f"DatasetConfig: max_points: expected >= min_points ({self.min_points}), "
                f"got {self.max_points}"
            )
        low, high = self.distance_range_m
        if not 0.2 <= low <= high <= 2.5:
            raise PerceptionError(
                "DatasetConfig: distance_range_m: expected within [0.2, 2.5] m, "
                f"got {self.distance_range_m}"
            )
        low, high = self.elevation_range_deg
        if not 5.0 <= low <= high <= 85.0:
            raise PerceptionError(
                "DatasetConfig: elevation_range_deg: expected within [5, 85] degrees, "
                f"got {self.elevation_range_deg}"
            )
        unknown = [v for v in self.variants or () if v not in VARIANTS]
        if unknown:
            raise PerceptionError(
                f"DatasetConfig: variants: unknown {unknown} (valid: {', '.join(VARIANTS)})"
            )

    def to_json(self) -> dict[str, object]:
        """Return the settings as a JSON-ready dict (``workers`` left out: it changes nothing)."""
        data = asdict(self)
        data.pop("workers")
        data["variants"] = list(self.variants) if self.variants else None
        return data


@dataclass(frozen=True)
class ShapeDataset:
    """Partial clouds with labels, stored flat: cloud ``k`` is ``points[offsets[k]:offsets[k+1]]``.

    Attributes:
        points: (P, 3) float32 points, m, world axes, each cloud centred on its centroid.
        offsets: (K + 1,) int64 start of each cloud in ``points``, then P.
        labels: (K, 7) float32 soft labels in ``shape_labels.OUTPUTS`` order.
        shape_index: (K,) int64 index of the generated shape each cloud shows.
        variant: (K,) int64 index into ``variant_names``.
        held_out: (K,) bool, True for clouds of held-out (unseen) variants.
        variant_names: Variant names indexed by ``variant``.
        seed: Generation seed.
        data_version: :data:`DATA_VERSION` of the generator that made it.
        config_json: The :class:`DatasetConfig` as JSON.
    """

    points: NDArray[np.float32]
    offsets: NDArray[np.int64]
    labels: NDArray[np.float32]
    shape_index: NDArray[np.int64]
    variant: NDArray[np.int64]
    held_out: NDArray[np.bool_]
    variant_names: tuple[str, ...]
    seed: int
    data_version: str = DATA_VERSION
    config_json: str = "{}"

    def __post_init__(self) -> None:
        """Check that the arrays agree.

        Raises:
            PerceptionError: On a shape or dtype mismatch.
        """
        count = len(self.labels)
        checks = (
            ("points", self.points, np.float32, (-1, 3)),
            ("offsets", self.offsets, np.int64, (count + 1,)),
            ("labels", self.labels, np.float32, (count, len(OUTPUTS))),
            ("shape_index", self.shape_index, np.int64, (count,)),
            ("variant", self.variant, np.int64, (count,)),
            ("held_out", self.held_out, np.bool_, (count,)),
        )
        for name, array, dtype, shape in checks:
            good_shape = array.ndim == len(shape) and all(
                s in (-1, a) for s, a in zip(shape, array.shape, strict=True)
            )
            if array.dtype != dtype or not good_shape:
                raise PerceptionError(
                    f"ShapeDataset: {name}: expected {np.dtype(dtype)} {shape}, "
                    f"got {array.dtype} {array.shape}"
                )
        if self.offsets[0] != 0 or self.offsets[-1] != len(self.points):
            raise PerceptionError("ShapeDataset: offsets must start at 0 and end at len(points)")

    def __len__(self) -> int:
        return len(self.labels)

    def cloud(self, k: int) -> NDArray[np.float64]:
        """Return cloud ``k`` as (N, 3) float64, m, centred, world axes."""
        return self.points[self.offsets[k] : self.offsets[k + 1]].astype(np.float64)

    def clouds(self) -> list[NDArray[np.float64]]:
        """Return every cloud, as :meth:`cloud`."""
        return [self.cloud(k) for k in range(len(self))]

    def subset(self, mask: NDArray[np.bool_]) -> ShapeDataset:
        """Return the clouds where the (K,) ``mask`` is True."""
        keep = np.flatnonzero(mask)
        clouds = [self.points[self.offsets[k] : self.offsets[k + 1]] for k in keep]
        sizes = np.array([len(c) for c in clouds], dtype=np.int64)
        return ShapeDataset(
            points=np.concatenate(clouds) if clouds else np.zeros((0, 3), np.float32),
            offsets=np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
            labels=self.labels[keep],
            shape_index=self.shape_index[keep],
            variant=self.variant[keep],
            held_out=self.held_out[keep],
            variant_names=self.variant_names,
            seed=self.seed,
            data_version=self.data_version,
            config_json=self.config_json,
        )

    def fingerprint(self) -> str:
        """Return a SHA-256 hex digest of the clouds and labels (equal data, equal digest)."""
        digest = hashlib.sha256()
        for array in (self.points, self.offsets, self.labels, self.shape_index, self.variant):
            digest.update(np.ascontiguousarray(array).tobytes())
        return digest.hexdigest()

    def save(self, path: Path) -> None:
        """Write the dataset to a compressed ``.npz`` file, atomically (the previous one kept).

        Raises:
            FileAccessError: If the file cannot be written (the path and the reason named).
        """
        meta = {
            "variant_names": list(self.variant_names),
            "seed": self.seed,
            "data_version": self.data_version,
            "config": json.loads(self.config_json),
        }
        buffer = io.BytesIO()
        np.savez_compressed(
            buffer,
            points=self.points,
            offsets=self.offsets,
            labels=self.labels,
            shape_index=self.shape_index,
            variant=self.variant,
            held_out=self.held_out,
            meta=np.array(json.dumps(meta)),
        )
        write_atomic(Path(path), buffer.getvalue())

    @classmethod
    def load(cls, path: Path) -> ShapeDataset:
        """Read a dataset written by :meth:`save`.

        Raises:
            PerceptionError: If the file is missing or not such a dataset.
        """
        try:
            with np.load(Path(path), allow_pickle=False) as data:
                arrays = {key: data[key] for key in data.files}
        except (OSError, ValueError) as exc:
            raise PerceptionError(f"{path}: cannot read a shape dataset: {exc}") from exc
        try:
            meta = json.loads(str(arrays.pop("meta")))
            return cls(
                **arrays,
                variant_names=tuple(meta["variant_names"]),
                seed=int(meta["seed"]),
                data_version=str(meta["data_version"]),
                config_json=json.dumps(meta["config"]),
            )
        except (KeyError, TypeError, json.JSONDecodeError) as exc:
            raise PerceptionError(f"{path}: not a shape dataset: {exc}") from exc


class ShapeRenderer:
    """A headless PyBullet client with a table, to render generated parts from many views.

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, config: DatasetConfig) -> None:
        """Connect a DIRECT client and build the table.

        Args:
            config: Views, camera and noise settings.
        """
        self.config = config
        self.client_id = p.connect(p.DIRECT)
        if self.client_id < 0:
            raise PerceptionError("ShapeRenderer: PyBullet cannot connect a physics client")
        half = [_TABLE_HALF_M, _TABLE_HALF_M, 0.02]
        collision = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=half, physicsClientId=self.client_id
        )
        visual = p.createVisualShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.client_id)
        p.createMultiBody(
            0.0, collision, visual, basePosition=[0.0, 0.0, -0.02], physicsClientId=self.client_id
        )

    def __enter__(self) -> ShapeRenderer:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect the client; closing twice does nothing."""
        if self.client_id >= 0:
            p.disconnect(physicsClientId=self.client_id)
            self.client_id = -1

    def views(self, shape: GeneratedShape, rng: np.random.Generator) -> list[NDArray[np.float32]]:
        """Render ``config.views_per_shape`` partial clouds of a part resting on the table.

        Args:
            shape: The part.
            rng: Draws the viewpoints, the noise and the subsampling.

        Returns:
            Up to ``views_per_shape`` (N, 3) float32 clouds, m, world axes, centred on their
            centroids; views with fewer than ``min_points`` points are left out.
        """
        body = spawn_object(self.client_id, shape.spec, resting_pose(shape.spec, 0.0, 0.0, 0.0))
        try:
            low, high = object_aabb(self.client_id, body)
            clouds = [self._view(low, high, rng) for _ in range(self.config.views_per_shape)]
        finally:
            p.removeBody(body, physicsClientId=self.client_id)
        return [c for c in clouds if c is not None]

    def _view(
        self, low: NDArray[np.float64], high: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float32] | None:
        """Render one random view of the body inside the box ``low``-``high``; None if too few."""
        cfg = self.config
        target = (low + high) / 2 + rng.uniform(-0.01, 0.01, 3) * (1, 1, 0)
        azimuth = rng.uniform(0.0, 2 * math.pi)
        elevation = math.radians(rng.uniform(*cfg.elevation_range_deg))
        distance = rng.uniform(*cfg.distance_range_m)
        direction = (
            math.cos(elevation) * math.cos(azimuth),
            math.cos(elevation) * math.sin(azimuth),
            math.sin(elevation),
        )
        eye = target + distance * np.array(direction)
        camera = RGBDCamera(
            self.client_id,
            look_at(eye.tolist(), target.tolist()),
            _window(cfg, float(np.linalg.norm(high - low)) / 2, distance),
            cfg.depth_noise,
        )
        rgb, depth = camera.render()
        K = camera.intrinsics.K
        mask = (depth > 0) & (depth < _table_depth(K, camera.T_world_camera, depth.shape) - 3e-4)
        noisy = cfg.depth_noise.apply(depth, K, rng)
        frame = CameraFrame(rgb, np.where(mask, noisy, 0.0), K, camera.T_world_camera)
        points = depth_to_points(frame)
        if len(points) < cfg.min_points:
            return None
        if len(points) > cfg.max_points:
            points = points[np.sort(rng.choice(len(points), cfg.max_points, replace=False))]
        return (points - points.mean(axis=0)).astype(np.float32)


def _window(config: DatasetConfig, radius_m: float, distance_m: float) -> CameraIntrinsics:
    """Return intrinsics of a square window of the camera that just holds a sphere of a radius."""
    half_angle = math.asin(min(radius_m / distance_m, 0.9))
    size = int(2 * config.focal_px * math.tan(half_angle) * 1.1) + 8
    size = min(max(size + size % 2, 32), 480)
    centre = (size - 1) / 2.0
    return CameraIntrinsics(size, size, config.focal_px, config.focal_px, centre, centre)


def _table_depth(
    K: NDArray[np.float64], T_world_camera: NDArray[np.float64], shape: tuple[int, ...]
) -> NDArray[np.float64]:
    """Return the (H, W) axial depth (m) of the table plane z = 0 per pixel (inf: no hit)."""
    height, width = shape
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], axis=-1)
    ray_z = rays @ T_world_camera[2, :3]
    eye_z = T_world_camera[2, 3]
    with np.errstate(divide="ignore"):
        # A camera ray with unit axial step reaches z = 0 after -eye_z / ray_z steps.
        depth = np.where(ray_z < 0, -eye_z / ray_z, np.inf)
    return np.asarray(depth, dtype=np.float64)


def _view_rng(seed: int, index: int) -> np.random.Generator:
    """Return the view generator of shape ``index``."""
    return np.random.default_rng([seed, index, 0x5EED])


def _render_chunk(
    config: DatasetConfig, seed: int, shapes: Sequence[GeneratedShape]
) -> list[tuple[int, list[NDArray[np.float32]]]]:
    """Render the views of some shapes in a fresh client (run in a worker process)."""
    with ShapeRenderer(config) as renderer:
        return [(s.index, renderer.views(s, _view_rng(seed, s.index))) for s in shapes]


def build_dataset(
    config: DatasetConfig, seed: int, progress: ProgressCallback | None = None
) -> ShapeDataset:
    """Generate shapes and render their partial clouds.

    Args:
        config: Sizes, views, camera and noise, and the number of worker processes.
        seed: The seed; the result is a function of ``(config, seed)`` alone.
        progress: Called as ``progress("render", shapes_done, shapes_total)``.

    Returns:
        The dataset, clouds in shape order, views in draw order.
    """
    shapes = generate_shapes(config.per_variant, seed, config.variants)
    chunk = max(1, min(25, len(shapes) // (4 * config.workers) or 1))
    chunks = [shapes[i : i + chunk] for i in range(0, len(shapes), chunk)]
    rendered: dict[int, list[NDArray[np.float32]]] = {}

    def collect(part: list[tuple[int, list[NDArray[np.float32]]]]) -> None:
        rendered.update(part)
        if progress is not None:
            progress("render", len(rendered), len(shapes))

    if config.workers == 1:
        for piece in chunks:
            collect(_render_chunk(config, seed, piece))
    else:
        # "spawn" gives each worker a clean interpreter: no forked torch or PyBullet state.
        # Its workers die with this process; an interrupt cancels the rest and kills them at once.
        with worker_pool(config.workers, get_context("spawn")) as pool:
            for part in pool.map(
                _render_chunk, [config] * len(chunks), [seed] * len(chunks), chunks
            ):
                collect(part)
    return _assemble(shapes, rendered, config, seed)


def _assemble(
    shapes: Sequence[GeneratedShape],
    rendered: dict[int, list[NDArray[np.float32]]],
    config: DatasetConfig,
    seed: int,
) -> ShapeDataset:
    """Flatten the rendered clouds of ``shapes`` into a dataset."""
    names = tuple(dict.fromkeys(s.variant for s in shapes))
    clouds, rows = [], []
    for shape in shapes:
        for cloud in rendered[shape.index]:
            clouds.append(cloud)
            rows.append(shape)
    sizes = np.array([len(c) for c in clouds], dtype=np.int64)
    return ShapeDataset(
        points=np.concatenate(clouds) if clouds else np.zeros((0, 3), np.float32),
        offsets=np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
        labels=np.array([s.label_vector() for s in rows], dtype=np.float32).reshape(
            -1, len(OUTPUTS)
        ),
        shape_index=np.array([s.index for s in rows], dtype=np.int64),
        variant=np.array([names.index(s.variant) for s in rows], dtype=np.int64),
        held_out=np.array([s.held_out for s in rows], dtype=np.bool_),
        variant_names=names,
        seed=seed,
        config_json=json.dumps(config.to_json(), sort_keys=True),
    )
