"""Tests of the foreign mesh objects: declarations, URDF and OBJ reading, the training split."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from toolsmith.perception.material.data import _catalogue_names
from toolsmith.worlds.catalogue import load_catalogue
from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.foreign import (
    YCB_FOLDER,
    family_folder,
    held_out_names,
    load_foreign,
    training_may_see,
)
from toolsmith.worlds.meshes import hull_boxes, read_obj_pieces, read_urdf
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.scenario import PlacedObject, Scenario, load_scenario
from toolsmith.worlds.world import World

needs_ycb = pytest.mark.skipif(
    not YCB_FOLDER.is_dir(), reason=f"{YCB_FOLDER} (../shared/data/meshes/ycb) is absent"
)


def test_the_split_is_fixed_by_family_and_number() -> None:
    assert training_may_see("catalogue")
    assert training_may_see("pybullet_data", "random_urdfs/000/000.urdf")
    assert training_may_see("pybullet_data", "random_urdfs/499/499.urdf")
    assert not training_may_see("pybullet_data", "random_urdfs/500/500.urdf")
    assert not training_may_see("pybullet_data", "random_urdfs/999/999.urdf")
    assert not training_may_see("pybullet_data", "objects/mug.urdf")
    assert not training_may_see("ycb", "YcbHammer/model.urdf")


def test_every_declared_foreign_object_is_test_only_and_kept_out_of_training() -> None:
    foreign = load_foreign()
    assert {"mug", "rubber_duck", "teddy"} <= set(foreign)
    blobs = [s for s in foreign.values() if s.kind == "blob"]
    assert len(blobs) == 40
    assert all(500 <= int(s.source.split("/")[1]) <= 999 for s in blobs)
    assert set(held_out_names(foreign)) == set(foreign)
    catalogue = load_catalogue()
    assert not set(catalogue.trainable()) & set(foreign)
    assert set(catalogue.trainable()) == set(load_catalogue(foreign=False))
    trained_on = {name for names in _catalogue_names().values() for name in names}
    assert not trained_on & set(foreign)


@needs_ycb
def test_ycb_objects_take_mass_and_friction_from_their_urdf() -> None:
    hammer = load_foreign()["ycb_hammer"]
    assert hammer.family == "ycb" and hammer.mass_kg == pytest.approx(0.665)
    assert hammer.friction == pytest.approx(1.0)
    assert (
        hammer.mesh is not None and Path(hammer.mesh.collision_file).name == "collision_vhacd.obj"
    )
    # Its visual mesh is not shipped: the collision mesh stands in.
    assert hammer.mesh.visual_file == hammer.mesh.collision_file
    assert len(hammer.parts) == len(read_obj_pieces(Path(hammer.mesh.collision_file))) == 9
    assert 0.3 < float(np.max(hammer.dimensions_m)) < 0.35


def test_hull_boxes_bound_every_piece(tmp_path: Path) -> None:
    obj = tmp_path / "two.obj"
    cube = "\n".join(f"v {x} {y} {z}" for x in (0, 1) for y in (0, 1) for z in (0, 1))
    obj.write_text(f"o a\n{cube}\nf 1 2 3 4\nf 5 6 7 8\no b\n{cube.replace('v 0', 'v 4')}\n"
                   "f 9 10 11 12\nf 13 14 15 16\n", encoding="utf-8")  # fmt: skip
    boxes = hull_boxes(obj, (0.01, 0.02, 0.03))
    assert [b.position for b in boxes] == [
        pytest.approx((0.005, 0.01, 0.015)),
        pytest.approx((0.025, 0.01, 0.015)),
    ]
    assert boxes[1].half_extents == pytest.approx((0.015, 0.01, 0.015))


def test_a_urdf_without_a_collision_mesh_is_named(tmp_path: Path) -> None:
    urdf = tmp_path / "box.urdf"
    urdf.write_text('<robot name="b"><link name="l"><collision><geometry><box size="1 1 1"/>'
                    "</geometry></collision></link></robot>", encoding="utf-8")  # fmt: skip
    with pytest.raises(ScenarioError, match=r"box\.urdf: expected a link with a collision mesh"):
        read_urdf(urdf)


def position(world: World, name: str) -> np.ndarray:
    """The body's base position (m)."""
    xyz, _ = p.getBasePositionAndOrientation(world.bodies[name], physicsClientId=world.client_id)
    return np.array(xyz)


def test_a_mesh_object_rests_on_the_table_and_the_camera_sees_it() -> None:
    from toolsmith.perception.segmentation import declared_objects, segment_scene

    base = load_scenario("woodworking-hit-nail")
    names = ("mug", "blob_512", "teddy")
    placed = tuple(PlacedObject(n, Pose.from_xyz_yaw(0.35 + 0.15 * i, 0.1, 0.6, 0.0))
                   for i, n in enumerate(names))  # fmt: skip
    scene = Scenario("meshes", base.domain, base.task, placed, base.props, 3)
    with World.create(scene) as world:
        start = {n: position(world, n) for n in names}
        world.step(240)
        for name in names:
            moved = np.linalg.norm(position(world, name) - start[name])
            assert moved < 0.005, name
            lowest = position(world, name)[2] + load_foreign()[name].aabb_local[0][2]
            assert lowest == pytest.approx(0.6, abs=0.003), name
        seen = segment_scene(world.camera.capture(), declared_objects(scene)).scene_objects()
    assert {o.name for o in seen} == set(names)
    assert all(len(o.points_world) > 100 for o in seen)


def test_a_shipped_copy_of_the_ycb_folder_is_read_in_place_of_the_shared_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import shutil

    from toolsmith.worlds import foreign

    if not YCB_FOLDER.is_dir():
        pytest.skip("../shared/data/meshes/ycb is absent")
    with pytest.raises(ScenarioError, match="expected one of \\('ycb',\\), got 'pybullet_data'"):
        foreign.use_shipped_family("pybullet_data", tmp_path)
    monkeypatch.setattr(foreign, "_SHIPPED", {})
    monkeypatch.setattr(foreign, "YCB_FOLDER", tmp_path / "no-shared")  # a machine without it
    load_foreign.cache_clear()
    try:
        assert "ycb_banana" not in load_foreign()
        copy = tmp_path / "shipped"
        shutil.copytree(YCB_FOLDER.resolve(), copy)
        foreign.use_shipped_family("ycb", copy)
        assert family_folder("ycb") == copy.resolve()
        banana = load_foreign()["ycb_banana"]  # the cache was dropped: read from the copy
        assert banana.mesh is not None
        assert Path(banana.mesh.collision_file).is_relative_to(copy.resolve())
    finally:
        load_foreign.cache_clear()
