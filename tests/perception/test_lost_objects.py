"""Objects lost between looks are found again: split from a neighbour's cluster, or farther away."""

from __future__ import annotations

import math
from types import MappingProxyType

import numpy as np
import pytest
from numpy.typing import NDArray

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.lost_objects import KnownModels, find_lost
from toolsmith.perception.registration import model_points
from toolsmith.perception.scene_object import SceneObject
from toolsmith.perception.segmentation import Binding, ObjectCluster, SceneSegmentation
from toolsmith.worlds.parts import Box


def _top(
    centre: tuple[float, float], half: tuple[float, float], height: float
) -> NDArray[np.float64]:
    """A box's top face and its sides as the camera's points (3 mm apart), world frame, m."""
    xs = np.arange(-half[0], half[0] + 1e-9, 0.003) + centre[0]
    ys = np.arange(-half[1], half[1] + 1e-9, 0.003) + centre[1]
    top = [(x, y, 0.6 + height) for x in xs for y in ys]
    side = [(x, centre[1] - half[1], z) for x in xs for z in np.arange(0.603, 0.6 + height, 0.003)]
    return np.array(top + side)


BOARD = _top((0.50, 0.0), (0.05, 0.03), 0.02)
PIECE = _top((0.65, 0.0), (0.02, 0.02), 0.01)


def _last() -> dict[str, SceneObject]:
    return {"board": SceneObject.from_points("board", BOARD),
            "piece": SceneObject.from_points("piece", PIECE)}  # fmt: skip


def _seen(
    bound: dict[str, NDArray[np.float64]], left: list[NDArray[np.float64]]
) -> SceneSegmentation:
    bindings = {
        n: Binding(n, ObjectCluster(i, pts), 0.0) for i, (n, pts) in enumerate(bound.items())
    }
    unmatched = tuple(n for n in ("board", "piece") if n not in bound)
    clusters = tuple(ObjectCluster(10 + i, pts) for i, pts in enumerate(left))
    return SceneSegmentation(MappingProxyType(bindings), unmatched, clusters)


def test_a_piece_pushed_against_the_board_is_split_off_the_boards_cluster() -> None:
    pushed = PIECE - np.array([0.08, 0.0, 0.0])  # its near edge now touches the board's
    merged = np.vstack([BOARD, pushed])
    segmentation, found = find_lost(_seen({"board": merged}, []), _last())
    assert [(f.name, f.how, f.source) for f in found] == [("piece", "split", "board")]
    piece = segmentation.bindings["piece"].cluster.points
    board = segmentation.bindings["board"].cluster.points
    assert len(piece) + len(board) == len(merged)
    assert abs(len(piece) - len(pushed)) <= 0.2 * len(pushed)
    assert np.linalg.norm(piece.mean(axis=0)[:2] - pushed.mean(axis=0)[:2]) < 0.005
    assert abs(found[0].moved_m - 0.08) < 0.006
    assert segmentation.unmatched_objects == ()


def test_a_cluster_that_did_not_grow_is_not_split() -> None:
    segmentation, found = find_lost(_seen({"board": BOARD}, []), _last())
    assert found == () and segmentation.unmatched_objects == ("piece",)
    assert len(segmentation.bindings["board"].cluster.points) == len(BOARD)


def test_a_piece_pushed_past_the_gate_is_found_in_a_leftover_of_its_size() -> None:
    far = PIECE + np.array([0.0, 0.18, 0.0])
    other = _top((0.65, -0.15), (0.06, 0.05), 0.03)  # nearer, but another size
    segmentation, found = find_lost(_seen({"board": BOARD}, [other, far]), _last())
    assert [(f.name, f.how) for f in found] == [("piece", "far")]
    assert np.array_equal(segmentation.bindings["piece"].cluster.points, far)
    assert [len(c.points) for c in segmentation.unmatched_clusters] == [len(other)]


def test_no_leftover_is_taken_from_a_prop_or_beyond_the_far_gate() -> None:
    near_prop = PIECE + np.array([0.0, 0.18, 0.0])
    segmentation, found = find_lost(
        _seen({"board": BOARD}, [near_prop]), _last(), keep_out=[(0.65, 0.2, 0.15)]
    )
    assert found == () and "piece" not in segmentation.bindings
    too_far = PIECE + np.array([0.0, 0.3, 0.0])
    _, found = find_lost(_seen({"board": BOARD}, [too_far]), _last())
    assert found == ()


def test_an_object_never_seen_before_is_not_looked_for() -> None:
    last = _last()
    del last["piece"]
    _, found = find_lost(_seen({"board": BOARD}, [PIECE]), last)
    assert found == ()


def test_a_board_that_slid_itself_is_not_cut_into_a_lost_piece() -> None:
    slid = BOARD + np.array([0.012, 0.0, 0.0])
    segmentation, found = find_lost(_seen({"board": slid}, []), _last())
    assert found == () and len(segmentation.bindings["board"].cluster.points) == len(slid)


def _turned(
    points: NDArray[np.float64], about: tuple[float, float], yaw_deg: float
) -> NDArray[np.float64]:
    """``points`` turned by ``yaw_deg`` about the vertical through ``about``."""
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    centred = points - np.array([*about, 0.0])
    turned = centred @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    return turned + np.array([*about, 0.0])


def _models() -> KnownModels:
    board = model_points([Box(half_extents=(0.05, 0.03, 0.01))])
    piece = model_points([Box(half_extents=(0.02, 0.02, 0.005))])
    return KnownModels({"board": board, "piece": piece}, {"board": 0.0, "piece": 0.0})


def _moved_board_and_pushed_piece() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The board slid 1.5 cm and turned 12 degrees, the piece pushed against its end."""
    board = _turned(BOARD, (0.5, 0.0), 12.0) + np.array([0.015, 0.0, 0.0])
    piece = PIECE - np.array([0.063, 0.0, 0.0])
    return board, piece


def test_the_split_by_models_finds_a_piece_against_a_board_that_moved_too() -> None:
    board, piece = _moved_board_and_pushed_piece()
    merged = np.vstack([board, piece])
    segmentation, found = find_lost(_seen({"board": merged}, []), _last(), models=_models())
    assert [(f.name, f.how, f.source) for f in found] == [("piece", "split by model", "board")]
    split = segmentation.bindings["piece"].cluster.points
    assert abs(len(split) - len(piece)) <= 0.15 * len(piece)
    assert np.linalg.norm(split.mean(axis=0)[:2] - piece.mean(axis=0)[:2]) < 0.004
    kept = segmentation.bindings["board"].cluster.points
    assert len(kept) + len(split) == len(merged)


def test_the_split_by_last_views_alone_cuts_the_moved_board_wrongly() -> None:
    board, piece = _moved_board_and_pushed_piece()
    merged = np.vstack([board, piece])
    segmentation, found = find_lost(_seen({"board": merged}, []), _last())
    split = segmentation.bindings["piece"].cluster.points if found else np.zeros((0, 3))
    wrong = not found or np.linalg.norm(split.mean(axis=0)[:2] - piece.mean(axis=0)[:2]) > 0.004
    assert wrong  # why the models are tried first


def test_a_neighbour_whose_view_took_the_piece_in_is_not_split_again() -> None:
    board, piece = _moved_board_and_pushed_piece()
    merged = np.vstack([board, piece])
    last = _last()
    last["board"] = SceneObject.from_points("board", merged)  # an earlier look bound it all
    segmentation, found = find_lost(_seen({"board": merged}, []), last, models=_models())
    assert found == ()  # it did not grow since: the known limit the grow check buys speed with
    assert segmentation.unmatched_objects == ("piece",)


def test_the_split_by_models_needs_the_neighbour_to_have_grown_by_the_piece() -> None:
    board, piece = _moved_board_and_pushed_piece()
    few = piece[: int(0.2 * len(PIECE))]  # fewer than MIN_SHARE of the piece's last points
    segmentation, found = find_lost(
        _seen({"board": np.vstack([board, few])}, []), _last(), models=_models()
    )
    assert found == () and "piece" not in segmentation.bindings


def test_the_models_split_nothing_off_a_cluster_their_model_explains() -> None:
    board, _ = _moved_board_and_pushed_piece()
    segmentation, found = find_lost(_seen({"board": board}, []), _last(), models=_models())
    assert found == () and segmentation.unmatched_objects == ("piece",)
    assert len(segmentation.bindings["board"].cluster.points) == len(board)


def test_without_the_neighbours_model_the_split_falls_back_to_the_last_views() -> None:
    pushed = PIECE - np.array([0.08, 0.0, 0.0])
    models = _models()
    only_piece = KnownModels({"piece": models.points["piece"]}, {})
    _, found = find_lost(
        _seen({"board": np.vstack([BOARD, pushed])}, []), _last(), models=only_piece
    )
    assert [(f.name, f.how) for f in found] == [("piece", "split")]


def test_known_models_are_checked_and_read_only() -> None:
    with pytest.raises(PerceptionError, match=r"KnownModels.points\['board'\]"):
        KnownModels({"board": np.zeros((2, 3))})
    with pytest.raises(PerceptionError, match="non-finite"):
        KnownModels({}, {"board": math.nan})
    known = _models()
    with pytest.raises(TypeError):
        known.points["other"] = np.zeros((3, 3))  # type: ignore[index]
