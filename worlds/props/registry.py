"""The prop registry, ``spawn_props`` (scenario prop specs -> props) and ``told_params``.

``told_params`` is what the robot is told of a prop: its kind, its fixed place and its
dimensions, never the state of its moving part (how deep the nail is, how far the screw has
turned, where the egg lies), which only the camera may tell it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.pose import Pose
from toolsmith.worlds.props.base import Prop, PropParams
from toolsmith.worlds.props.nail import NailProp
from toolsmith.worlds.props.pan import PanProp
from toolsmith.worlds.props.pane import PaneProp
from toolsmith.worlds.props.pot import PotProp
from toolsmith.worlds.props.rake_zone import RakeZoneProp
from toolsmith.worlds.props.screw import ScrewProp

PROP_KINDS: dict[str, type[Prop]] = {
    "nail": NailProp,
    "screw": ScrewProp,
    "pan": PanProp,
    "pot": PotProp,
    "rake_zone": RakeZoneProp,
    "pane": PaneProp,
}
"""Prop kind (as written in scenario files) -> prop class."""

TOOL_PROPS: dict[str, str] = {
    "hammer": "nail",
    "screwdriver": "screw",
    "spatula": "pan",
    "ladle": "pot",
    "rake": "rake_zone",
    "squeegee": "pane",
}
"""Tool -> the kind of prop whose check tells whether that tool worked."""

_POSE_KEYS = ("position", "yaw")


@dataclass(frozen=True)
class ToldProp:
    """A prop as the robot is told it: what it is, where its fixed body stands, its sizes.

    Attributes:
        kind: the registry name, e.g. ``"nail"`` (a key of :data:`PROP_KINDS`).
        pose: the prop frame in the world as the scenario places it (z up, origin on the
            supporting surface; position in m). A prop's fixed body never leaves it.
        params: the kind's parameters (dimensions in m, thresholds), as the scenario sets them.
    """

    kind: str
    pose: Pose
    params: PropParams

    def __post_init__(self) -> None:
        """Check that ``kind`` is registered and ``params`` is that kind's parameter type.

        Raises:
            ScenarioError: an unknown kind (the known ones are listed) or parameters of
                another kind.
        """
        if self.kind not in PROP_KINDS:
            known = ", ".join(sorted(PROP_KINDS))
            raise ScenarioError(f"ToldProp.kind: unknown prop kind {self.kind!r} (known: {known})")
        if not isinstance(self.pose, Pose):
            raise ScenarioError(f"ToldProp.pose: expected a Pose, got {type(self.pose).__name__}")
        wanted = PROP_KINDS[self.kind].params_type
        if not isinstance(self.params, wanted):
            raise ScenarioError(
                f"ToldProp.params: expected {wanted.__name__}, got {type(self.params).__name__}"
            )


def told_params(prop: Prop) -> ToldProp:
    """Return what the robot is told of ``prop``: its kind, fixed pose and parameters.

    Nothing of the prop's moving state is read: ``pose`` and ``params`` are set when the prop
    is built from the scenario and never change. The parameters include the moving part's
    starting state (the nail's ``protrusion_m``, as the scenario set it), which the readings use
    only as a bound of where to look.

    Args:
        prop: a built prop.

    Returns:
        The told prop.
    """
    return ToldProp(prop.kind, prop.pose, prop.params)


def spawn_props(
    client_id: int, specs: Sequence[Mapping[str, object]], seed: int, source: str = "props"
) -> list[Prop]:
    """Create the props described by ``specs`` in the client.

    Each spec is ``{"kind": KIND, "pose": {"position": [x, y, z], "yaw": rad}, ...}``; any
    other keys override the kind's parameters (e.g. ``"depth_threshold_mm": 8``). ``yaw`` is
    optional (0). Prop ``i`` draws its random placement from ``numpy.random.default_rng([seed,
    i])``, so the same seed gives the same layout and adding a prop leaves the others alone.

    Args:
        client_id: the PyBullet physics client.
        specs: the prop specs, e.g. a scenario file's ``props`` list.
        seed: the scenario seed.
        source: names the specs' origin in error messages, e.g. ``"cooking.json: props"``.

    Returns:
        The props, in the order of ``specs``.

    Raises:
        ScenarioError: naming ``source[i]`` and the field, for an unknown kind (the valid
            kinds are listed), a malformed pose or an unknown or invalid parameter.
    """
    props: list[Prop] = []
    for index, spec in enumerate(specs):
        where = f"{source}[{index}]"
        if not isinstance(spec, Mapping):
            raise ScenarioError(f"{where}: expected an object, got {type(spec).__name__}")
        prop_type = _prop_type(spec.get("kind"), where)
        pose = _parse_pose(spec.get("pose"), f"{where}.pose")
        overrides = {k: v for k, v in spec.items() if k not in ("kind", "pose")}
        params = prop_type.params_type.from_overrides(overrides, where)
        rng = np.random.default_rng([seed, index])
        props.append(prop_type(client_id, pose, params, rng))
    return props


def _prop_type(kind: object, where: str) -> type[Prop]:
    """Return the class registered for ``kind``, or raise naming the valid kinds."""
    if not isinstance(kind, str):
        raise ScenarioError(f"{where}.kind: expected a string, got {kind!r}")
    if kind not in PROP_KINDS:
        raise ScenarioError(
            f"{where}.kind: unknown prop kind {kind!r} (known: {', '.join(sorted(PROP_KINDS))})"
        )
    return PROP_KINDS[kind]


def _parse_pose(value: object, where: str) -> Pose:
    """Parse ``{"position": [x, y, z], "yaw": rad}`` into an upright ``Pose``."""
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{where}: expected an object with position and yaw, got {value!r}")
    unknown = sorted(set(value) - set(_POSE_KEYS))
    if unknown:
        raise ScenarioError(f"{where}: unknown keys {unknown} (known: position, yaw)")
    position = value.get("position")
    if not isinstance(position, Sequence) or isinstance(position, str) or len(position) != 3:
        raise ScenarioError(f"{where}.position: expected 3 numbers [x, y, z], got {position!r}")
    x, y, z = (_number(v, f"{where}.position") for v in position)
    yaw = _number(value.get("yaw", 0.0), f"{where}.yaw")
    return Pose.from_xyz_yaw(x, y, z, yaw)


def _number(value: object, where: str) -> float:
    """Return ``value`` as a float, or raise unless it is a finite number (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ScenarioError(f"{where}: expected a finite number, got {value!r}")
    return float(value)
