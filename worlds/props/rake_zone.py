"""The rake's prop: small items scattered on the table and a marked target zone nearer the robot."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.props.base import Prop, PropParams, seeded_rng
from toolsmith.worlds.props.shapes import (
    body_positions,
    box,
    compose,
    create_body,
    create_visual_body,
    to_local,
    to_world,
)

_ZONE = (0.2, 0.8, 0.3, 0.45)
_ITEM = (0.85, 0.55, 0.15, 1.0)
_ZONE_THICKNESS_M = 0.0005
_MAX_TRIES = 10_000


@dataclass(frozen=True)
class RakeZoneParams(PropParams):
    """Parameters of the rake prop (defaults in brackets).

    Attributes:
        item_count: M, the items scattered [6].
        item_size_m: side of each cube item [0.025].
        item_mass_kg: mass of each item [0.03].
        item_friction: lateral friction of the items [0.5].
        scatter_length_m: extent of the scatter region along the prop's x [0.16].
        scatter_width_m: extent of the scatter region along the prop's y [0.3].
        zone_offset_m: distance from the scatter centre to the zone centre, along -x [0.25].
        zone_length_m: extent of the target zone along x [0.12].
        zone_width_m: extent of the target zone along y [0.3].
        min_items: N, the items that must end in the zone [3].
    """

    item_count: int = 6
    item_size_m: float = 0.025
    item_mass_kg: float = 0.03
    item_friction: float = 0.5
    scatter_length_m: float = 0.16
    scatter_width_m: float = 0.3
    zone_offset_m: float = 0.25
    zone_length_m: float = 0.12
    zone_width_m: float = 0.3
    min_items: int = 3

    def _check_relations(self) -> None:
        """N <= M, and the zone lies wholly outside the scatter region."""
        if self.min_items > self.item_count:
            raise ScenarioError(
                f"min_items: {self.min_items} is more than item_count {self.item_count}"
            )
        gap = self.zone_offset_m - (self.scatter_length_m + self.zone_length_m) / 2
        if gap <= self.item_size_m:
            raise ScenarioError(
                f"zone_offset_m: the zone must start more than one item size beyond the "
                f"scatter region (gap {gap:g} m)"
            )


class RakeZoneProp(Prop):
    """M small cubes scattered in a region, and a visual-only target zone to rake them into.

    The items are cubes drawn uniformly in the scatter region (seeded), at least 1.5 item sizes
    apart, with random yaw. The zone is a thin translucent rectangle with no collision shape,
    so it does not hinder the items; it only marks the area.

    Threshold: ``items_in_zone >= min_items`` (N = 3 of M = 6). An item counts when its centre
    lies inside the zone rectangle and within 5 cm of the surface (so an item held up in the
    air does not count). Why: a rake, a comb or a toothed piece drawn toward the robot catches
    every item across its width, so most of the six arrive together; a thin stick drawn the same
    way only catches items on its narrow path (in the tests, over six seeds, a 32 cm comb pulls
    in all six every time, a 1 cm stick none or one). Half of the items separates the two.

    The prop frame is ``pose``: origin at the centre of the scatter region on the surface, z up;
    the robot is toward -x, so raking pulls along -x into the zone.
    """

    kind = "rake_zone"
    params_type = RakeZoneParams

    params: RakeZoneParams

    def _build(self, rng: np.random.Generator | None) -> None:
        """Create the prop's bodies (see the class docstring)."""
        client_id, pose = self.client_id, self.pose
        prm = self.params
        self.zone_pose = compose(pose, Pose((-prm.zone_offset_m, 0.0, 0.0)))
        zone_half = (prm.zone_length_m / 2, prm.zone_width_m / 2, _ZONE_THICKNESS_M / 2)
        zone = box(zone_half, (0.0, 0.0, _ZONE_THICKNESS_M / 2))
        self.zone_id = create_visual_body(client_id, (zone,), self.zone_pose, _ZONE)
        generator = seeded_rng(rng)
        self.item_ids = [self._item(xy, generator) for xy in self._item_spots(generator)]
        self.body_ids.extend((self.zone_id, *self.item_ids))

    def _item_spots(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """Return (M, 2) float64 item centres (m) in the prop frame, by rejection sampling."""
        prm = self.params
        half = np.array([prm.scatter_length_m, prm.scatter_width_m]) / 2 - prm.item_size_m
        spots: list[NDArray[np.float64]] = []
        for _ in range(_MAX_TRIES):
            spot = rng.uniform(-half, half)
            if all(np.linalg.norm(spot - s) >= 1.5 * prm.item_size_m for s in spots):
                spots.append(spot)
                if len(spots) == prm.item_count:
                    return np.array(spots)
        raise ScenarioError(
            f"item_count: could not place {prm.item_count} items of {prm.item_size_m} m in the "
            "scatter region; make it larger or the items fewer"
        )

    def _item(self, local_xy: NDArray[np.float64], rng: np.random.Generator) -> int:
        """Create one cube resting on the surface at ``local_xy`` (prop frame) with random yaw."""
        prm = self.params
        half = prm.item_size_m / 2
        yaw = float(rng.uniform(-np.pi, np.pi))
        local = Pose.from_xyz_yaw(float(local_xy[0]), float(local_xy[1]), half, yaw)
        return create_body(
            self.client_id,
            (box((half, half, half)),),
            compose(self.pose, local),
            prm.item_mass_kg,
            _ITEM,
            prm.item_friction,
        )

    def measure(self) -> dict[str, float]:
        """Return ``items_in_zone``: how many item centres lie in the zone, on the surface."""
        prm = self.params
        local = to_local(self.zone_pose, body_positions(self.client_id, self.item_ids))
        inside = (np.abs(local[:, 0]) < prm.zone_length_m / 2) & (
            np.abs(local[:, 1]) < prm.zone_width_m / 2
        )
        low = local[:, 2] < 0.05
        return {"items_in_zone": float(np.count_nonzero(inside & low))}

    @property
    def threshold(self) -> str:
        """What success requires."""
        return f"items_in_zone >= {self.params.min_items}"

    def _passes(self, measured: Mapping[str, float]) -> bool:
        """At least N items in the zone."""
        return measured["items_in_zone"] >= self.params.min_items

    def target_position(self) -> tuple[float, float, float]:
        """The far (+x) edge of the scatter region at the surface, in the world (m).

        A rake is put down here and pulled along ``pull_direction`` into the zone.
        """
        return to_world(self.pose, (self.params.scatter_length_m / 2, 0.0, 0.0))

    def pull_direction(self) -> tuple[float, float, float]:
        """The unit world vector along which to rake: the prop's -x axis."""
        origin = np.asarray(self.pose.position)
        direction = np.asarray(to_world(self.pose, (-1.0, 0.0, 0.0))) - origin
        return (float(direction[0]), float(direction[1]), float(direction[2]))

    def zone_centre(self) -> tuple[float, float, float]:
        """The centre of the target zone on the surface, in the world (m)."""
        x, y, z = self.zone_pose.position
        return (x, y, z)
