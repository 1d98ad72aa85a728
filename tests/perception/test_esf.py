from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from toolsmith.perception.errors import PointCloudError
from toolsmith.perception.esf import (
    BINS,
    ESF_BLOCKS,
    ESF_LENGTH,
    esf_descriptor,
    esf_descriptors,
    trace_lines,
    voxel_indices,
)
from toolsmith.perception.io.esf_csv import read_features_csv
from toolsmith.perception.io.ply import read_ply

PCL_TARGET = 0.95
"""Mean cosine similarity to PCL's descriptors that the real scans must reach."""


def _cosine(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    return float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))


def _block(descriptor: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    i = ESF_BLOCKS.index(name)
    return descriptor[i * BINS : (i + 1) * BINS]


def _sphere(n: int, seed: int = 1) -> NDArray[np.float64]:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return np.asarray(v / np.linalg.norm(v, axis=1, keepdims=True), dtype=np.float64)


def _plane(n: int, seed: int = 2) -> NDArray[np.float64]:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), np.zeros(n)])


def _cylinder(n: int, seed: int = 3) -> NDArray[np.float64]:
    rng = np.random.default_rng(seed)
    t = rng.uniform(0, 2 * np.pi, n)
    return np.column_stack([0.2 * np.cos(t), 0.2 * np.sin(t), rng.uniform(-1, 1, n)])


def _rotation(seed: int) -> NDArray[np.float64]:
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return np.asarray(q * np.linalg.det(q), dtype=np.float64)


# Shape of the output and the histogram layout.


def test_descriptor_is_640_non_negative_values_summing_to_one() -> None:
    d = esf_descriptor(_sphere(800))
    assert d.shape == (ESF_LENGTH,) == (640,)
    assert d.dtype == np.float64
    assert (d >= 0).all()
    assert d.sum() == pytest.approx(1.0)


def _block_sums(d: NDArray[np.float64]) -> dict[str, float]:
    return {name: float(_block(d, name).sum()) for name in ESF_BLOCKS}


def _check_layout(d: NDArray[np.float64]) -> None:
    """Counts implied by the block weights: 3 sides per triangle, one ratio per mixed side."""
    s = _block_sums(d)
    triangles = (s["d3_in"] + s["d3_out"]) / 0.5 + s["d3_mix"]
    sides = s["d2_in"] / 0.5 + (s["d2_out"] + s["d2_mix"]) / 2.0
    assert sides == pytest.approx(3 * triangles, rel=1e-4)
    assert s["d2_mix"] == pytest.approx(2 * s["d2_ratio"], rel=1e-4)


def test_block_weights_follow_pcl_layout() -> None:
    _check_layout(esf_descriptor(_cylinder(1500)))


def test_pcl_rows_have_the_same_layout(shared_data: Path) -> None:
    for row in read_features_csv(shared_data / "real_scans" / "pcl_esf_sample.csv"):
        assert row.features.sum() == pytest.approx(1.0, abs=1e-4)
        _check_layout(row.features)


@pytest.mark.parametrize("samples", [500, 3000])
def test_sample_count_is_a_parameter(samples: int) -> None:
    d = esf_descriptor(_sphere(300), samples=samples)
    s = _block_sums(d)
    # The D3 blocks count each triangle once (in and out weighted 0.5, mixed 1), so one
    # triangle is worth their weighted total over the sample count; every bin holds whole ones.
    one = ((s["d3_in"] + s["d3_out"]) / 0.5 + s["d3_mix"]) / samples
    weighted = [_block(d, "d3_in") / 0.5, _block(d, "d3_out") / 0.5, _block(d, "d3_mix")]
    counts = np.concatenate(weighted) / one
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    assert (counts > 0.5).sum() > 5


# Determinism and invariances.


def test_same_seed_same_descriptor_and_other_seed_close() -> None:
    cloud = _cylinder(1200)
    a = esf_descriptor(cloud, seed=4)
    np.testing.assert_array_equal(a, esf_descriptor(cloud, seed=4))
    np.testing.assert_array_equal(a, esf_descriptor(cloud, seed=np.random.default_rng(4)))
    b = esf_descriptor(cloud, seed=5)
    assert not np.array_equal(a, b)
    assert _cosine(a, b) > 0.99


@pytest.mark.parametrize("shape", [_sphere, _plane, _cylinder], ids=lambda f: f.__name__)
def test_invariant_to_rotation_translation_and_scale(shape: object) -> None:
    assert callable(shape)
    cloud = shape(1500)
    moved = (cloud @ _rotation(7).T) * 3.7 + np.array([5.0, -2.0, 11.0])
    assert _cosine(esf_descriptor(cloud, 0), esf_descriptor(moved, 0)) > 0.99
    assert _cosine(esf_descriptor(cloud, 0), esf_descriptor(moved, 9)) > 0.99
    assert _cosine(esf_descriptor(cloud * 1e-3, 0), esf_descriptor(cloud, 0)) > 0.995


def test_different_shapes_give_different_descriptors() -> None:
    d = {f.__name__: esf_descriptor(f(1500), 0) for f in (_sphere, _plane, _cylinder)}
    again = esf_descriptor(_sphere(1500, seed=11), 3)
    assert _cosine(d["_sphere"], again) > 0.99
    assert _cosine(d["_sphere"], d["_plane"]) < 0.5
    assert _cosine(d["_sphere"], d["_cylinder"]) < 0.5
    assert _cosine(d["_plane"], d["_cylinder"]) < 0.5
    # A plane's chords run through occupied voxels, a sphere's through its empty inside.
    assert _block(d["_plane"], "d2_in").sum() > 10 * _block(d["_sphere"], "d2_in").sum()


def test_batch_matches_one_at_a_time() -> None:
    clouds = [_sphere(400), _plane(300)]
    rows = esf_descriptors(clouds, seed=3)
    rng = np.random.default_rng(3)
    assert rows.shape == (2, 640)
    for row, cloud in zip(rows, clouds, strict=True):
        np.testing.assert_array_equal(row, esf_descriptor(cloud, rng))


# The voxel grid and the line walk.


def test_voxel_index_convention() -> None:
    coords = np.array([[-32.0, -0.5, 0.0], [-31.5, 0.5, 32.0], [-1e-9, 1.0, 31.2]])
    assert voxel_indices(coords).tolist() == [[0, 31, 31], [0, 32, 63], [31, 32, 63]]


def _reference_walk(
    start: tuple[int, int, int], end: tuple[int, int, int]
) -> list[tuple[int, ...]]:
    """Textbook 3-D Bresenham, stepping the dominant axis, stopping one voxel short of the end."""
    delta = [e - s for s, e in zip(start, end, strict=True)]
    spans = [abs(d) for d in delta]
    major = (
        0 if spans[0] >= spans[1] and spans[0] >= spans[2] else (1 if spans[1] >= spans[2] else 2)
    )
    minors = [a for a in range(3) if a != major]
    length = spans[major]
    errors = {a: 2 * spans[a] - length for a in minors}
    pos = list(start)
    visited = []
    for _ in range(max(length, 1)):
        visited.append(tuple(pos))
        for a in minors:
            if errors[a] > 0:
                pos[a] += 1 if delta[a] > 0 else -1
                errors[a] -= 2 * length
            errors[a] += 2 * spans[a]
        pos[major] += 1 if delta[major] > 0 else -1
    return visited


def test_line_walk_matches_textbook_bresenham() -> None:
    rng = np.random.default_rng(0)
    occupancy = rng.random(64**3) < 0.5
    starts = rng.integers(0, 64, size=(400, 3))
    ends = rng.integers(0, 64, size=(400, 3))
    ends[:20] = starts[:20]  # zero-length lines walk one voxel
    ends[20:40] = starts[20:40] + np.array([5, 5, -5])  # ties between dominant axes
    ends = np.clip(ends, 0, 63)
    inside, walked = trace_lines(occupancy, starts, ends)
    grid = occupancy.reshape(64, 64, 64)
    for i in range(len(starts)):
        voxels = _reference_walk(tuple(starts[i]), tuple(ends[i]))
        assert walked[i] == len(voxels)
        assert inside[i] == sum(bool(grid[v]) for v in voxels)


# Bad input.


@pytest.mark.parametrize(
    ("points", "message"),
    [
        (np.zeros((2, 3)), r"N >= 3, got shape \(2, 3\)"),
        (np.zeros((5, 2)), r"got shape \(5, 2\)"),
        (np.array([[0, 0, 0], [1, 1, np.inf], [2, 0, 1.0]]), "finite"),
        (np.ones((10, 3)), "more than one place"),
        (np.outer(np.arange(50.0), [1.0, 2.0, 3.0]), "collinear"),
    ],
    ids=["two-points", "2d", "inf", "one-place", "collinear"],
)
def test_bad_clouds_raise(points: NDArray[np.float64], message: str) -> None:
    with pytest.raises(PointCloudError, match=message):
        esf_descriptor(points)


# Agreement with PCL on the recorded real scans.


def test_real_scans_agree_with_pcl(shared_data: Path) -> None:
    scans = shared_data / "real_scans"
    similarities = []
    for row in read_features_csv(scans / "pcl_esf_sample.csv"):
        ours = esf_descriptor(read_ply(scans / row.name).points, seed=0)
        similarities.append(_cosine(ours, row.features))
    assert len(similarities) == 6
    assert min(similarities) > 0.9
    assert float(np.mean(similarities)) >= PCL_TARGET
