"""Physical materials of catalogue objects: density, friction, restitution and pierceability.

The values are representative of the everyday objects in the paper's dataset, not of one alloy
or species. Friction and restitution are PyBullet coefficients: PyBullet multiplies the
restitution of the two bodies in contact and combines their friction coefficients, so each value
describes the material against a typical hard tabletop.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from toolsmith.worlds.errors import ScenarioError


@dataclass(frozen=True)
class Material:
    """One material and its physical constants.

    Attributes:
        name: Lower-case material name, e.g. ``"wood"``.
        density_kg_m3: Mass density in kg/m^3.
        lateral_friction: Coulomb friction coefficient (PyBullet ``lateralFriction``).
        restitution: Coefficient of restitution in [0, 1].
        rolling_friction: PyBullet ``rollingFriction``, damps rolling of round parts.
        spinning_friction: PyBullet ``spinningFriction``, damps spinning about the contact normal.
        pierceable: Whether a screwdriver tip can be driven into it (foam, paper).
        justification: One line on where the numbers come from.
    """

    name: str
    density_kg_m3: float
    lateral_friction: float
    restitution: float
    rolling_friction: float
    spinning_friction: float
    pierceable: bool
    justification: str

    def __post_init__(self) -> None:
        """Reject non-physical constants.

        Raises:
            ScenarioError: If a constant is negative, non-finite or out of range.
        """
        where = f"material {self.name!r}"
        if not self.name or self.name != self.name.lower():
            raise ScenarioError(f"{where}: name must be non-empty lower case")
        positive = {"density_kg_m3": self.density_kg_m3, "lateral_friction": self.lateral_friction}
        for field, value in positive.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ScenarioError(f"{where}: {field}: expected a positive number, got {value}")
        small = {
            "rolling_friction": self.rolling_friction,
            "spinning_friction": self.spinning_friction,
        }
        for field, value in small.items():
            if not (math.isfinite(value) and 0.0 <= value < 1.0):
                raise ScenarioError(f"{where}: {field}: expected a number in [0, 1), got {value}")
        if not 0.0 <= self.restitution <= 1.0:
            raise ScenarioError(f"{where}: restitution: expected [0, 1], got {self.restitution}")


ROLLING_FRICTION = 0.001
"""Shared rolling friction: enough to stop coins and rolls creeping forever, far below sliding."""

SPINNING_FRICTION = 0.001
"""Shared spinning friction, for the same reason."""

_TABLE: tuple[tuple[str, float, float, float, bool, str], ...] = (
    # name, density kg/m^3, lateral friction, restitution, pierceable, justification
    ("metal", 7800.0, 0.40, 0.30, False,
     "steel 7850 kg/m^3 (tins, pliers, bowls); dry steel on wood mu 0.3-0.5"),
    ("wood", 650.0, 0.50, 0.35, False,
     "pine to beech 500-750 kg/m^3; dry wood on wood mu 0.25-0.6"),
    ("plastic", 1050.0, 0.35, 0.40, False,
     "PP/ABS/PS 900-1200 kg/m^3; hard plastic on wood mu 0.3-0.4, fairly bouncy"),
    ("paper", 700.0, 0.50, 0.10, True,
     "paperboard and card 600-900 kg/m^3; fibrous, grippy, absorbs impacts"),
    ("foam", 60.0, 0.90, 0.05, True,
     "EPS/PU/EVA craft foams 20-150 kg/m^3; high friction, nearly dead impacts"),
    ("ceramic", 2400.0, 0.45, 0.30, False,
     "stoneware and porcelain 2300-2500 kg/m^3; glazed ceramic on wood mu 0.4-0.5"),
    ("organic", 500.0, 0.70, 0.10, False,
     "food from bread (250) to fruit (900 kg/m^3); soft moist surfaces grip, do not bounce"),
)  # fmt: skip

MATERIALS: Mapping[str, Material] = MappingProxyType(
    {
        name: Material(
            name, density, friction, restitution, ROLLING_FRICTION, SPINNING_FRICTION, pierce, why
        )
        for name, density, friction, restitution, pierce, why in _TABLE
    }
)
"""Every material by name; a frozen mapping."""

DATASET_MATERIALS: tuple[str, ...] = ("metal", "wood", "plastic", "paper", "foam")
"""The five materials of the paper's 58-object dataset."""


def get_material(name: str) -> Material:
    """Return the material called ``name``.

    Args:
        name: A key of ``MATERIALS``.

    Returns:
        The material.

    Raises:
        ScenarioError: If the name is unknown (the message lists the valid names).
    """
    try:
        return MATERIALS[name]
    except KeyError:
        valid = ", ".join(sorted(MATERIALS))
        raise ScenarioError(f"unknown material {name!r} (valid: {valid})") from None
