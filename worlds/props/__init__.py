"""Task props with physical success checks, one per tool.

Each prop is built in a given PyBullet client at a given ``Pose`` and judges success by reading
the physics state (joint positions, body poses), never a flag: ``prop.measure()`` returns the
quantities and ``prop.check()`` a ``PropCheck``.

| tool        | kind      | measured                         | success (defaults)             |
|-------------|-----------|----------------------------------|--------------------------------|
| hammer      | nail      | nail_depth_mm                    | depth >= 5 mm (F_res 30 N)     |
| screwdriver | screw     | screw_turn_deg                   | turn >= 90 deg (tau_f 0.3 N·m) |
| spatula     | pan       | pancake_normal_z, pancake_in_pan | normal_z < -0.5 and in the pan |
| ladle       | pot       | spheres_in_bowl                  | >= 2 of 12 spheres in the bowl |
| rake        | rake_zone | items_in_zone                    | >= 3 of 6 items in the zone    |
| squeegee    | pane      | dirt_wiped_fraction              | >= 0.6 of 40 particles wiped   |

Each prop class's docstring justifies its threshold; its parameter dataclass documents every
parameter with units and defaults. Scenario files create props through ``spawn_props``.
"""

from __future__ import annotations

from toolsmith.worlds.props.base import Prop, PropCheck, PropParams
from toolsmith.worlds.props.nail import NailParams, NailProp
from toolsmith.worlds.props.pan import PanParams, PanProp
from toolsmith.worlds.props.pane import PaneParams, PaneProp
from toolsmith.worlds.props.pot import PotParams, PotProp
from toolsmith.worlds.props.rake_zone import RakeZoneParams, RakeZoneProp
from toolsmith.worlds.props.registry import PROP_KINDS, TOOL_PROPS, spawn_props
from toolsmith.worlds.props.screw import ScrewParams, ScrewProp

__all__ = [
    "PROP_KINDS",
    "TOOL_PROPS",
    "NailParams",
    "NailProp",
    "PanParams",
    "PanProp",
    "PaneParams",
    "PaneProp",
    "PotParams",
    "PotProp",
    "Prop",
    "PropCheck",
    "PropParams",
    "RakeZoneParams",
    "RakeZoneProp",
    "ScrewParams",
    "ScrewProp",
    "spawn_props",
]
