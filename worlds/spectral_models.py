"""Parametric NIR reflectance models (740-1070 nm), one per material.

The SCiO file has no wood, metal, paper or food scans, so these come from a model:

    R(l) = level * (1 + slope * (l - 905 nm) / 100 nm)
                 * prod_i (1 - d_i * exp(-(l - c_i)^2 / (2 w_i^2)))

a smooth baseline (``level`` is the reflectance at mid-band, ``slope`` its relative change per
100 nm) times Gaussian absorption bands of fractional depth ``d_i`` at ``c_i`` with width
``w_i``. In this range the bands are overtones: the O-H second overtone of water near 970-980 nm
and the C-H third overtone near 910-930 nm. Each object draws its own parameters (level
uniform in its range, slope normal, band depth x U(0.7, 1.3), centre + N(0, 3 nm), width
x U(0.85, 1.15)), so objects of one material differ as real ones do. The foam, plastic and
ceramic models stand in for the real scans when ``../shared/data`` is absent; their ranges
follow those scans.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from toolsmith.worlds.errors import ScenarioError

MID_BAND_NM = 905.0
DEPTH_JITTER = 0.3
CENTRE_JITTER_NM = 3.0
WIDTH_JITTER = 0.15


@dataclass(frozen=True)
class AbsorptionBand:
    """A Gaussian absorption band.

    Attributes:
        centre_nm: Band centre (nm).
        width_nm: Gaussian standard deviation (nm).
        depth: Fraction of the baseline absorbed at the centre, in [0, 1).
    """

    centre_nm: float
    width_nm: float
    depth: float

    def __post_init__(self) -> None:
        """Reject non-physical bands."""
        if not (self.width_nm > 0.0 and 0.0 <= self.depth < 1.0):
            raise ScenarioError(f"band at {self.centre_nm} nm: expected width > 0, depth in [0, 1)")


@dataclass(frozen=True)
class ReflectanceModel:
    """A material's reflectance model and its per-object spread.

    Attributes:
        level_range: (low, high) of the mid-band reflectance, drawn uniformly per object.
        slope: Mean relative baseline change per 100 nm.
        slope_sd: Standard deviation of the slope across objects.
        bands: Absorption bands.
        justification: Where the numbers come from.
    """

    level_range: tuple[float, float]
    slope: float
    slope_sd: float
    bands: tuple[AbsorptionBand, ...]
    justification: str

    def sample(
        self, wavelengths_nm: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """Return one object's clean (K,) reflectance at ``wavelengths_nm``.

        Args:
            wavelengths_nm: (K,) wavelengths in nm.
            rng: Source of the object's parameter variation.

        Returns:
            (K,) float64 reflectance in [0, 1].
        """
        level = rng.uniform(*self.level_range)
        slope = rng.normal(self.slope, self.slope_sd)
        bands = tuple(
            AbsorptionBand(
                band.centre_nm + rng.normal(0.0, CENTRE_JITTER_NM),
                band.width_nm * rng.uniform(1.0 - WIDTH_JITTER, 1.0 + WIDTH_JITTER),
                min(0.95, band.depth * rng.uniform(1.0 - DEPTH_JITTER, 1.0 + DEPTH_JITTER)),
            )
            for band in self.bands
        )
        return reflectance(wavelengths_nm, level, slope, bands)


def reflectance(
    wavelengths_nm: NDArray[np.float64],
    level: float,
    slope: float,
    bands: tuple[AbsorptionBand, ...],
) -> NDArray[np.float64]:
    """Evaluate the model (see the module docstring) and clip it to [0, 1].

    Args:
        wavelengths_nm: (K,) wavelengths in nm.
        level: Mid-band (905 nm) baseline reflectance.
        slope: Relative baseline change per 100 nm.
        bands: Absorption bands.

    Returns:
        (K,) float64 reflectance.
    """
    x = (wavelengths_nm - MID_BAND_NM) / 100.0
    values = level * (1.0 + slope * x)
    for band in bands:
        values = values * (
            1.0
            - band.depth * np.exp(-0.5 * ((wavelengths_nm - band.centre_nm) / band.width_nm) ** 2)
        )
    return np.asarray(np.clip(values, 0.0, 1.0), dtype=np.float64)


def _band(centre_nm: float, width_nm: float, depth: float) -> AbsorptionBand:
    """Shorthand for a band."""
    return AbsorptionBand(centre_nm, width_nm, depth)


PARAMETRIC_MODELS: Mapping[str, ReflectanceModel] = MappingProxyType(
    {
        "wood": ReflectanceModel(
            (0.35, 0.60),
            0.06,
            0.02,
            (_band(925.0, 12.0, 0.04), _band(975.0, 22.0, 0.08)),
            "lignin darkens the short end (rising baseline); cellulose/lignin C-H 3rd overtone "
            "near 925 nm; bound water (8-12 % moisture) O-H 2nd overtone near 975 nm",
        ),
        "paper": ReflectanceModel(
            (0.70, 0.85),
            0.01,
            0.01,
            (_band(925.0, 12.0, 0.02), _band(975.0, 22.0, 0.035)),
            "bleached cellulose: bright and flat; the same C-H and O-H bands as wood, shallower "
            "(little lignin, about 5 % moisture)",
        ),
        "metal": ReflectanceModel(
            (0.50, 0.85),
            0.015,
            0.01,
            (_band(830.0, 45.0, 0.04),),
            "free-electron reflectance: high and featureless, slightly rising; one broad shallow "
            "dip near 830 nm from aluminium's interband transition (about 1.5 eV)",
        ),
        "organic": ReflectanceModel(
            (0.40, 0.65),
            -0.03,
            0.02,
            (_band(970.0, 25.0, 0.18), _band(925.0, 12.0, 0.03)),
            "food is 40-90 % water: a deep liquid-water O-H band at 970 nm (as in the skin scans "
            "of the SCiO file), plus C-H of fats and starch near 925 nm",
        ),
        "foam": ReflectanceModel(
            (0.40, 0.85),
            -0.01,
            0.01,
            (_band(915.0, 10.0, 0.015),),
            "fallback for the real foam scans: strongly scattering, nearly flat, a faint polymer "
            "C-H band; levels as in the file (0.4-0.85 for light foams)",
        ),
        "plastic": ReflectanceModel(
            (0.10, 0.75),
            -0.04,
            0.03,
            (_band(925.0, 8.0, 0.05), _band(1015.0, 10.0, 0.03)),
            "fallback for the real plastic scans: narrow C-H dips near 925 and 1015 nm as in the "
            "pill-bottle and Vaseline-bottle scans, gently falling baseline",
        ),
        "ceramic": ReflectanceModel(
            (0.15, 0.75),
            0.05,
            0.08,
            (),
            "fallback for the real ceramic scans: fired clay and glaze have no overtone bands; "
            "dark glazes rise towards the NIR (black bowl and plate scans), white ones fall",
        ),
    }
)
"""Reflectance model by material name."""
