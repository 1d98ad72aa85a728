"""A depth noise model of structured-light / active-stereo RGB-D sensors (Kinect, RealSense D4xx).

The model corrupts a noise-free metric depth image in four documented steps:

1. **Axial noise**: Gaussian along the ray with the standard deviation of Nguyen, Izadi and
   Lovell, "Modeling Kinect Sensor Noise for Improved 3D Reconstruction and Tracking" (3DIMPVT
   2012), eq. 2: ``sigma(z, theta) = a + b * (z - z0)^2 + c / sqrt(z) * theta^2 / (pi/2 - theta)^2``
   with ``a = 1.2 mm``, ``b = 1.9 mm/m^2``, ``z0 = 0.4 m``, ``c = 0.1 mm m^0.5``; ``theta`` is the
   angle between the surface normal and the viewing ray. At the default camera's 1 m working
   distance a surface facing the camera gets sigma ~ 1.9 mm.
2. **Grazing-angle dropouts**: surfaces seen at more than ``max_incidence_deg`` from their normal
   return nothing (the projected pattern is too stretched to match). Normals come from the
   depth image itself, so the one-pixel rims at depth discontinuities drop out too, as the
   shadowed edges of a real sensor do.
3. **Random missing pixels**: each remaining pixel drops out with probability ``dropout_rate``.
4. **Quantisation**: depth is rounded to multiples of ``quantisation_m`` (the RealSense Z16
   format at its default depth unit of 1 mm).

A missing return is depth 0.0, the RealSense convention.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class DepthNoise:
    """Parameters of the depth noise model; the defaults are Nguyen et al.'s Kinect fit.

    Attributes:
        axial_a_m: Constant term ``a`` of the axial standard deviation (m).
        axial_b_per_m: Quadratic coefficient ``b`` (1/m, i.e. m of sigma per m^2 of distance).
        axial_z0_m: Distance ``z0`` of the smallest noise (m).
        angle_c: Coefficient ``c`` of the incidence-angle term (m^1.5); 0 disables the term.
        max_incidence_deg: Pixels seen at a larger angle from their normal drop out (degrees);
            90 disables grazing dropouts.
        dropout_rate: Probability that any other pixel drops out, in [0, 1].
        quantisation_m: Depth step (m); 0 disables quantisation.
    """

    axial_a_m: float = 0.0012
    axial_b_per_m: float = 0.0019
    axial_z0_m: float = 0.4
    angle_c: float = 0.0001
    max_incidence_deg: float = 80.0
    dropout_rate: float = 0.002
    quantisation_m: float = 0.001

    def __post_init__(self) -> None:
        """Check that every parameter is finite and in range."""
        for field in fields(self):
            value = getattr(self, field.name)
            if not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
                raise ValueError(
                    f"DepthNoise: {field.name}: expected a finite number >= 0, got {value!r}"
                )
        if self.dropout_rate > 1:
            raise ValueError(
                f"DepthNoise: dropout_rate: expected at most 1, got {self.dropout_rate}"
            )
        if self.max_incidence_deg > 90:
            raise ValueError(
                f"DepthNoise: max_incidence_deg: expected at most 90, got {self.max_incidence_deg}"
            )

    @classmethod
    def none(cls) -> DepthNoise:
        """Return a model that changes nothing: ideal depth, no dropouts, no quantisation."""
        return cls(0.0, 0.0, 0.0, 0.0, 90.0, 0.0, 0.0)

    def sigma_m(
        self, depth_m: NDArray[np.float64], incidence_rad: NDArray[np.float64] | None = None
    ) -> NDArray[np.float64]:
        """Return the axial standard deviation for depths (and incidence angles).

        Args:
            depth_m: Depths (any shape), m; must be positive.
            incidence_rad: Angles between normal and viewing ray (same shape), rad; the angle
                term is left out when absent.

        Returns:
            Standard deviations, same shape as ``depth_m``, m.
        """
        sigma = self.axial_a_m + self.axial_b_per_m * (depth_m - self.axial_z0_m) ** 2
        if incidence_rad is not None and self.angle_c > 0:
            # The fit covers angles up to about 80 degrees; beyond 85 the term would explode.
            theta = np.minimum(incidence_rad, np.radians(85.0))
            sigma = sigma + self.angle_c / np.sqrt(depth_m) * theta**2 / (np.pi / 2 - theta) ** 2
        return np.asarray(sigma, dtype=np.float64)

    def apply(
        self,
        depth_m: NDArray[np.float64],
        K: NDArray[np.float64],
        rng: np.random.Generator,
    ) -> NDArray[np.float64]:
        """Return a noisy copy of a noise-free depth image.

        Args:
            depth_m: (H, W) float64 axial depth in m, 0 where there is no return.
            K: (3, 3) float64 pinhole intrinsics of the image, pixels.
            rng: The random generator; the result is a function of its state.

        Returns:
            (H, W) float64 depth in m, 0 where there is no return.
        """
        valid = depth_m > 0
        incidence = incidence_angles_rad(depth_m, K)
        noisy = depth_m + rng.standard_normal(depth_m.shape) * self.sigma_m(
            np.where(valid, depth_m, 1.0), incidence
        )
        keep = valid & (incidence <= np.radians(self.max_incidence_deg))
        keep &= rng.random(depth_m.shape) >= self.dropout_rate
        if self.quantisation_m > 0:
            noisy = np.round(noisy / self.quantisation_m) * self.quantisation_m
        return np.where(keep & (noisy > 0), noisy, 0.0)


def incidence_angles_rad(
    depth_m: NDArray[np.float64], K: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Return, per pixel, the angle between the surface normal and the viewing ray.

    Normals are the cross product of the image-space gradients of the back-projected points.
    Pixels without depth, and pixels next to one, get pi/2 (a grazing view).

    Args:
        depth_m: (H, W) float64 axial depth in m, 0 where there is no return.
        K: (3, 3) float64 pinhole intrinsics, pixels.

    Returns:
        (H, W) float64 angles in [0, pi/2], rad.
    """
    height, width = depth_m.shape
    ray_x = ((np.arange(width, dtype=np.float64) - K[0, 2]) / K[0, 0])[None, :]
    ray_y = ((np.arange(height, dtype=np.float64) - K[1, 2]) / K[1, 1])[:, None]
    px, py, pz = ray_x * depth_m, ray_y * depth_m, depth_m
    du = [np.gradient(c, axis=1) for c in (px, py, pz)]
    dv = [np.gradient(c, axis=0) for c in (px, py, pz)]
    nx = du[1] * dv[2] - du[2] * dv[1]
    ny = du[2] * dv[0] - du[0] * dv[2]
    nz = du[0] * dv[1] - du[1] * dv[0]
    dot = np.abs(nx * ray_x + ny * ray_y + nz)
    norm = np.sqrt((nx * nx + ny * ny + nz * nz) * (ray_x * ray_x + ray_y * ray_y + 1.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        cosine = np.where(norm > 0, dot / norm, 0.0)
    angles = np.arccos(np.clip(cosine, 0.0, 1.0))
    valid = depth_m > 0
    # np.gradient reads both neighbours, so a pixel beside a hole has a meaningless normal.
    near_hole = ~valid
    near_hole[:, 1:] |= ~valid[:, :-1]
    near_hole[:, :-1] |= ~valid[:, 1:]
    near_hole[1:, :] |= ~valid[:-1, :]
    near_hole[:-1, :] |= ~valid[1:, :]
    return np.where(near_hole, np.pi / 2, angles)
