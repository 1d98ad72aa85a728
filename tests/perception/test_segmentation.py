"""Clustering and binding: synthetic clouds with known answers, and the default PyBullet world."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pybullet as p
import pytest
from numpy.typing import NDArray

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.scene_object import SceneObject
from toolsmith.perception.segmentation import (
    DeclaredObject,
    ObjectCluster,
    SceneSegmentation,
    SegmentationConfig,
    bind_clusters,
    cluster_points,
    declared_objects,
    seen_again,
    segment_scene,
    size_of,
)
from toolsmith.perception.synthetic_scenes import Block, TrueLabels, overhead_frame, true_labels
from toolsmith.worlds.camera import RGBDCamera
from toolsmith.worlds.depth_noise import DepthNoise
from toolsmith.worlds.scenario import DEFAULT_SCENARIO
from toolsmith.worlds.world import World


def blob(centre: tuple[float, float, float], n: int = 200, size: float = 0.02) -> NDArray:
    """A dense cube of points (1 point per ~3 mm) around ``centre``."""
    rng = np.random.default_rng(int(1000 * abs(sum(centre))) + n)
    return np.asarray(centre) + rng.uniform(-size / 2, size / 2, (n, 3))


def cluster_at(label: int, x: float, y: float = 0.0) -> ObjectCluster:
    return ObjectCluster(label, blob((x, y, 0.62)))


def test_two_boxes_on_a_plane_make_two_bound_clusters() -> None:
    blocks = [Block(0.4, 0.1, 0.03, 0.02, 0.04), Block(0.6, -0.15, 0.05, 0.04, 0.02)]
    frame = overhead_frame(blocks, noise=DepthNoise(), seed=2)
    # Declared positions are off by 2 cm and given in the other order.
    declared = [
        DeclaredObject("flat", (0.62, -0.13, 0.6)),
        DeclaredObject("tall", (0.38, 0.1, 0.6)),
    ]
    result = segment_scene(frame, declared)
    assert list(result.bindings) == ["flat", "tall"]
    assert result.unmatched_objects == ()
    assert result.unmatched_clusters == ()
    tall, flat = result.bindings["tall"].cluster, result.bindings["flat"].cluster
    np.testing.assert_allclose(tall.centroid[:2], (0.4, 0.1), atol=0.005)
    np.testing.assert_allclose(flat.centroid[:2], (0.6, -0.15), atol=0.005)
    assert result.bindings["tall"].distance_m == pytest.approx(0.02, abs=0.005)
    assert result.cloud is not None
    # DBSCAN leaves a few flying pixels of the tops' rims as noise.
    assert len(tall.points) + len(flat.points) > 0.95 * len(result.cloud.points)


def test_clusters_are_sorted_by_size_and_specks_dropped() -> None:
    points = np.concatenate([blob((0, 0, 0), 150), blob((0.2, 0, 0), 300), blob((0.4, 0, 0), 8)])
    clusters = cluster_points(points, SegmentationConfig(min_cluster_points=20))
    assert [len(c.points) for c in clusters] == [300, 150]
    assert [c.label for c in clusters] == [0, 1]
    np.testing.assert_allclose(clusters[0].centroid, (0.2, 0, 0), atol=0.003)
    assert cluster_points(np.zeros((0, 3))) == ()


def test_the_dbscan_radius_decides_what_joins() -> None:
    # Two blobs whose facing sides are 12 mm apart: one cluster at eps 15 mm, two at 8 mm.
    points = np.concatenate([blob((0, 0, 0)), blob((0.032, 0, 0))])
    assert len(cluster_points(points, SegmentationConfig(eps_m=0.015))) == 1
    assert len(cluster_points(points, SegmentationConfig(eps_m=0.008))) == 2


def test_hungarian_matching_beats_greedy_nearest() -> None:
    # Greedy in declaration order would give "a" cluster 0 (2.5 cm) and leave "b" 10 cm away
    # from cluster 1, past the gate; the assignment of least total distance binds both.
    clusters = [cluster_at(0, 0.0), cluster_at(1, 0.06)]
    declared = [DeclaredObject("a", (0.025, 0.0, 0.6)), DeclaredObject("b", (-0.04, 0.0, 0.6))]
    result = bind_clusters(clusters, declared)
    assert result.bindings["a"].cluster.label == 1
    assert result.bindings["b"].cluster.label == 0
    assert result.unmatched_objects == ()


def test_a_remembered_size_keeps_two_objects_that_swapped_places_apart() -> None:
    # A big and a small block 5 cm apart; the priors say the big one is nearer the small
    # cluster. By position alone they are swapped; with the sizes seen before they are not.
    big = ObjectCluster(0, blob((0.0, 0.0, 0.62), n=800, size=0.06))
    small = ObjectCluster(1, blob((0.05, 0.0, 0.62), size=0.02))
    places = {"big": (0.04, 0.0, 0.6), "small": (0.01, 0.0, 0.6)}
    blind = bind_clusters([big, small], [DeclaredObject(n, xyz) for n, xyz in places.items()])
    assert blind.bindings["big"].cluster.label == 1  # by distance alone: the wrong cluster
    sizes = {"big": size_of(big.points), "small": size_of(small.points)}
    assert sizes["big"][0] > 2 * sizes["small"][0]
    assert list(sizes["big"]) == sorted(sizes["big"], reverse=True)
    declared = [DeclaredObject(n, xyz, sizes[n]) for n, xyz in places.items()]
    result = bind_clusters([big, small], declared)
    assert result.bindings["big"].cluster.label == 0
    assert result.bindings["small"].cluster.label == 1


def test_seen_again_takes_the_last_position_and_size_and_keeps_unseen_priors() -> None:
    seen = SceneObject.from_points("a", blob((0.3, 0.1, 0.62)))
    declared = [DeclaredObject("a", (0.25, 0.1, 0.6)), DeclaredObject("b", (0.5, 0.0, 0.6))]
    again = seen_again([seen], declared)
    assert again[0].position_m == pytest.approx(tuple(seen.centroid))
    assert again[0].size_m == size_of(seen.points_world)
    assert again[1] == declared[1]
    with pytest.raises(PerceptionError, match=r"size_m: expected 3 finite numbers >= 0"):
        DeclaredObject("c", (0.0, 0.0, 0.0), (0.1, -0.1, 0.0))


def test_the_gate_leaves_far_objects_and_clusters_unmatched() -> None:
    clusters = [cluster_at(0, 0.3), cluster_at(1, 0.7, 0.3)]
    declared = [DeclaredObject("here", (0.31, 0.0, 0.6)), DeclaredObject("gone", (0.3, -0.3, 0.6))]
    result = bind_clusters(clusters, declared)
    assert list(result.bindings) == ["here"]
    assert result.unmatched_objects == ("gone",)
    assert [c.label for c in result.unmatched_clusters] == [1]
    report = result.report()
    assert "bound 1 of 2 declared objects" in report
    assert "not found (occluded, too small, or moved): gone" in report
    x, y, z = clusters[1].centroid
    assert f"unnamed cluster of 200 points at ({x:.3f}, {y:.3f}, {z:.3f}) m" in report


def test_fragments_over_the_same_footprint_are_merged() -> None:
    main = ObjectCluster(0, blob((0.3, 0.0, 0.62), 300, 0.04))
    fragment = ObjectCluster(1, blob((0.34, 0.0, 0.60), 60, 0.01))
    prop = ObjectCluster(2, blob((0.3, 0.2, 0.62), 300, 0.04))
    declared = [DeclaredObject("bowl", (0.3, 0.0, 0.6))]
    result = bind_clusters([main, fragment, prop], declared)
    binding = result.bindings["bowl"]
    assert binding.fragments == 1
    assert len(binding.cluster.points) == 360
    assert [c.label for c in result.unmatched_clusters] == [2]
    apart = bind_clusters([main, fragment], declared, SegmentationConfig(merge_gap_m=0.005))
    assert apart.bindings["bowl"].fragments == 0
    assert [c.label for c in apart.unmatched_clusters] == [1]
    # A near wall 9.5 cm from the declared centre, past the 8 cm gate, is still a fragment,
    # and so is the bulk when the matching picked the wall.
    wide = ObjectCluster(0, blob((0.3, 0.0, 0.62), 600, 0.14))
    wall = ObjectCluster(3, blob((0.395, 0.0, 0.62), 60, 0.01))
    assert bind_clusters([wide, wall], declared).bindings["bowl"].fragments == 1
    off = [DeclaredObject("bowl", (0.36, 0.0, 0.6))]
    picked_wall = bind_clusters([wide, wall], off).bindings["bowl"]
    assert (picked_wall.cluster.label, picked_wall.fragments) == (3, 1)
    assert len(picked_wall.cluster.points) == 660
    # A large neighbour beside the object would drag the joint centroid out of the gate.
    big = ObjectCluster(4, blob((0.42, 0.0, 0.62), 2000, 0.12))
    beside = bind_clusters([main, big], declared)
    assert beside.bindings["bowl"].fragments == 0
    assert [c.label for c in beside.unmatched_clusters] == [4]


def test_duplicate_declared_names_are_an_error() -> None:
    declared = [DeclaredObject("a", (0, 0, 0)), DeclaredObject("a", (1, 0, 0))]
    with pytest.raises(PerceptionError, match="declared\\[1\\]: duplicate name 'a'"):
        bind_clusters([cluster_at(0, 0.0)], declared)
    with pytest.raises(PerceptionError, match="position_m: expected 3 finite numbers"):
        DeclaredObject("b", (0.0, float("nan"), 0.0))
    with pytest.raises(PerceptionError, match="gate_m: expected > 0"):
        SegmentationConfig(gate_m=0.0)


def test_scene_objects_carry_the_bound_points() -> None:
    result = bind_clusters([cluster_at(0, 0.3)], [DeclaredObject("x", (0.3, 0.0, 0.6))])
    (obj,) = result.scene_objects()
    assert obj.name == "x"
    np.testing.assert_allclose(obj.pose.position, result.bindings["x"].cluster.centroid)
    assert obj.material is None and obj.spectrum is None


@pytest.fixture(scope="module")
def default_world() -> Iterator[World]:
    with World.create(DEFAULT_SCENARIO) as world:
        yield world


@pytest.fixture(scope="module")
def default_view(default_world: World) -> tuple[SceneSegmentation, TrueLabels]:
    frame = default_world.camera.capture()
    return segment_scene(frame, declared_objects(default_world.scenario)), true_labels(
        default_world
    )


def test_every_visible_object_of_the_default_scene_gets_its_own_cluster(
    default_world: World, default_view: tuple[SceneSegmentation, TrueLabels]
) -> None:
    result, truth = default_view
    visible = [n for n, b in default_world.bodies.items() if truth.visible_pixels(b) >= 30]
    assert len(visible) == 10
    assert set(result.bindings) >= set(visible)
    for name in visible:
        body = default_world.bodies[name]
        cluster = result.bindings[name].cluster
        majority, share = truth.majority(cluster.points)
        assert majority == body, name
        assert share > 0.7, name
        np.testing.assert_allclose(cluster.centroid, truth.visible_centroid(body), atol=0.012)
        position, _ = p.getBasePositionAndOrientation(body, physicsClientId=default_world.client_id)
        assert np.hypot(*(cluster.centroid[:2] - position[:2])) < 0.05, name


def test_the_pan_is_left_as_an_unnamed_cluster(
    default_world: World, default_view: tuple[SceneSegmentation, TrueLabels]
) -> None:
    result, truth = default_view
    pan_body = truth.majority(result.unmatched_clusters[0].points)[0]
    assert pan_body not in default_world.bodies.values()
    assert pan_body not in (default_world.table_id, default_world.robot_id)
    np.testing.assert_allclose(result.unmatched_clusters[0].centroid[:2], (0.5, -0.32), atol=0.02)


def test_a_second_camera_adds_the_sides_the_first_cannot_see(
    default_world: World, default_view: tuple[SceneSegmentation, TrueLabels]
) -> None:
    single, _ = default_view
    side = RGBDCamera.looking_at(default_world.client_id, (0.5, 0.95, 1.3), (0.5, 0.1, 0.6), seed=3)
    frames = [default_world.camera.capture(), side.capture()]
    merged = segment_scene(frames, declared_objects(default_world.scenario))
    assert merged.cloud is not None and merged.cloud.frames == 2
    assert set(merged.bindings) == set(default_world.bodies)
    before = sum(len(b.cluster.points) for b in single.bindings.values())
    after = sum(len(b.cluster.points) for b in merged.bindings.values())
    assert after > 1.2 * before

    # The beans tin (r = 3.7 cm at (0.32, 0.26)) turns the back of its +y side to the fixed
    # camera and its front to the side camera.
    def back_side(points: NDArray) -> int:
        face = (points[:, 1] > 0.285) & (points[:, 0] < 0.31) & (points[:, 2] < 0.70)
        return int(np.sum(face))

    assert back_side(single.bindings["beans_tin"].cluster.points) == 0
    assert back_side(merged.bindings["beans_tin"].cluster.points) > 50
