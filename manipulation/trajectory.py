"""Joint trajectories: the sampled ``Trajectory``, toppra time parameterisation, ruckig moves."""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import ruckig
import toppra
import toppra.algorithm
import toppra.constraint
from numpy.typing import NDArray

from toolsmith.manipulation.errors import ManipulationError

logger = logging.getLogger(__name__)

WAYPOINT_SPACING_RAD = 0.1
"""Paths are resampled to waypoints this far apart (largest joint step) before the spline fit, so
the cubic spline stays close to the collision-checked straight segments."""

GRIDPOINTS_PER_WAYPOINT = 8
"""TOPP-RA gridpoints per resampled waypoint (between 100 and 2000 in all)."""

SAME_WAYPOINT_RAD = 1e-4
"""Waypoints closer than this (largest joint difference) count as one. TOPP-RA finds a path of
1e-6 to 1e-4 rad infeasible; a move home from a few microradians off home was refused so."""


@dataclass(frozen=True)
class Trajectory:
    """A time-sampled joint trajectory.

    Attributes:
        times: (T,) float64 seconds from the start, strictly increasing, ``times[0] == 0``.
        positions: (T, dof) float64 joint positions, rad.
        velocities: (T, dof) float64 joint velocities, rad/s.
        accelerations: (T, dof) float64 joint accelerations, rad/s^2.
        joint_names: the dof joint names, in column order.
    """

    times: NDArray[np.float64]
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    accelerations: NDArray[np.float64]
    joint_names: tuple[str, ...]

    def __post_init__(self) -> None:
        """Check shapes, finiteness and time order; store read-only float64 copies."""
        times = np.array(self.times, dtype=np.float64)
        if times.ndim != 1 or times.size < 1:
            raise ValueError(f"Trajectory.times: expected shape (T,), got {times.shape}")
        if times[0] != 0.0 or np.any(np.diff(times) <= 0.0):
            raise ValueError("Trajectory.times: must start at 0 and increase strictly")
        shape = (times.size, len(self.joint_names))
        for name in ("positions", "velocities", "accelerations"):
            values = np.array(getattr(self, name), dtype=np.float64)
            if values.shape != shape:
                raise ValueError(f"Trajectory.{name}: expected shape {shape}, got {values.shape}")
            if not np.all(np.isfinite(values)):
                raise ValueError(f"Trajectory.{name}: non-finite value")
            values.flags.writeable = False
            object.__setattr__(self, name, values)
        times.flags.writeable = False
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "joint_names", tuple(self.joint_names))

    @property
    def duration(self) -> float:
        """Length of the trajectory in seconds."""
        return float(self.times[-1])

    def at(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Return (q, qd, qdd) at time ``t`` s, interpolated linearly and clamped to the ends."""
        if t <= 0.0:
            k, w = 0, 0.0
        elif t >= self.duration:
            k, w = self.times.size - 1, 0.0
        else:
            k = int(np.searchsorted(self.times, t, side="right")) - 1
            w = (t - self.times[k]) / (self.times[k + 1] - self.times[k])
        nxt = min(k + 1, self.times.size - 1)
        q = (1.0 - w) * self.positions[k] + w * self.positions[nxt]
        qd = (1.0 - w) * self.velocities[k] + w * self.velocities[nxt]
        qdd = (1.0 - w) * self.accelerations[k] + w * self.accelerations[nxt]
        return q, qd, qdd


def validate_limits(
    kind: str, limits: Sequence[float] | NDArray[np.float64], joint_names: Sequence[str]
) -> NDArray[np.float64]:
    """Return ``limits`` as a (dof,) float64 array after checking it.

    Raises:
        ValueError: naming the joint whose ``kind`` limit is non-finite or not positive, or
            when the number of limits differs from the number of joints.
    """
    values = np.asarray(limits, dtype=np.float64).reshape(-1)
    if values.shape[0] != len(joint_names):
        raise ValueError(
            f"{kind} limits: expected {len(joint_names)} values (one per joint), got {values.size}"
        )
    for name, value in zip(joint_names, values, strict=True):
        if not math.isfinite(value) or value <= 0.0:
            raise ValueError(f"{kind} limit of joint {name!r} must be finite and > 0, got {value}")
    return values


def time_parameterize(
    path: Sequence[NDArray[np.float64]] | NDArray[np.float64],
    vel_limits: Sequence[float] | NDArray[np.float64],
    acc_limits: Sequence[float] | NDArray[np.float64],
    joint_names: Sequence[str],
    dt: float,
) -> Trajectory | None:
    """Return the time-optimal trajectory along ``path`` under the limits, or None if infeasible.

    The waypoints are resampled at most ``WAYPOINT_SPACING_RAD`` apart, joined by a cubic spline
    over the cumulative joint-space arc length, and parameterised with TOPP-RA under symmetric
    joint velocity and acceleration bounds, starting and ending at rest; the result is sampled
    every ``dt`` seconds (plus the final instant).

    Args:
        path: waypoints (N, dof) rad, N >= 1.
        vel_limits: (dof,) rad/s, positive.
        acc_limits: (dof,) rad/s^2, positive.
        joint_names: the dof joint names.
        dt: sampling period, s.

    Raises:
        ValueError: on invalid limits (naming the joint), a bad path shape, or ``dt <= 0``.
    """
    vmax = validate_limits("velocity", vel_limits, joint_names)
    amax = validate_limits("acceleration", acc_limits, joint_names)
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0, got {dt}")
    waypoints = _resample(np.asarray(path, dtype=np.float64), len(joint_names))
    if waypoints.shape[0] == 1:
        return _rest_trajectory(waypoints[0], joint_names)
    result = _toppra(waypoints, vmax, amax)
    if result is None:
        logger.info("time_parameterize: TOPP-RA found the path infeasible under the limits")
        return None
    return _sample_within_limits(result, vmax, amax, tuple(joint_names), dt)


def _toppra(
    waypoints: NDArray[np.float64], vmax: NDArray[np.float64], amax: NDArray[np.float64]
) -> toppra.interpolator.AbstractGeometricPath | None:
    """Fit the spline and solve TOPP-RA from rest to rest; None when infeasible."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1))])
    spline = toppra.SplineInterpolator(arc / arc[-1], waypoints)
    constraints = [
        toppra.constraint.JointVelocityConstraint(np.stack([-vmax, vmax], axis=1)),
        toppra.constraint.JointAccelerationConstraint(np.stack([-amax, amax], axis=1)),
    ]
    count = int(np.clip(GRIDPOINTS_PER_WAYPOINT * waypoints.shape[0], 100, 2000))
    instance = toppra.algorithm.TOPPRA(
        constraints,
        spline,
        gridpoints=np.linspace(0.0, 1.0, count),
        parametrizer="ParametrizeConstAccel",
    )
    return instance.compute_trajectory(0.0, 0.0)


def _sample_within_limits(
    result: toppra.interpolator.AbstractGeometricPath,
    vmax: NDArray[np.float64],
    amax: NDArray[np.float64],
    joint_names: tuple[str, ...],
    dt: float,
) -> Trajectory:
    """Sample ``result`` every ``dt``, slowed down uniformly if a sample breaks a limit.

    TOPP-RA enforces the limits at its gridpoints only; between them the constant-acceleration
    parametrisation can exceed them by a few percent. Stretching time by ``r`` divides
    velocities by ``r`` and accelerations by ``r**2`` along the same path.
    """
    duration = float(result.duration)
    ratio = 1.0
    for _ in range(4):
        times = _sample_times(duration * ratio, dt)
        native = np.minimum(times / ratio, duration)
        velocities = np.asarray(result(native, 1)) / ratio
        accelerations = np.asarray(result(native, 2)) / ratio**2
        excess = max(
            float(np.max(np.abs(velocities) / vmax)),
            math.sqrt(float(np.max(np.abs(accelerations) / amax))),
        )
        if excess <= 1.0:
            break
        ratio *= excess * 1.001
    return Trajectory(times, np.asarray(result(native)), velocities, accelerations, joint_names)


def _resample(waypoints: NDArray[np.float64], dof: int) -> NDArray[np.float64]:
    """Drop repeated waypoints and insert points so no joint moves more than the spacing.

    Waypoints within :data:`SAME_WAYPOINT_RAD` of the last kept one are dropped; a path that
    moves at all still ends exactly at its last waypoint, and one that moves less stays at its
    first (the trajectory is then at rest).
    """
    if waypoints.ndim != 2 or waypoints.shape[1] != dof or waypoints.shape[0] < 1:
        raise ValueError(f"path: expected shape (N, {dof}) with N >= 1, got {waypoints.shape}")
    kept = [waypoints[0]]
    for q in waypoints[1:]:
        if np.max(np.abs(q - kept[-1])) > SAME_WAYPOINT_RAD:
            kept.append(q)
    if len(kept) > 1:
        kept[-1] = waypoints[-1]
    out = [kept[0]]
    for a, b in itertools.pairwise(kept):
        count = max(1, int(np.ceil(np.max(np.abs(b - a)) / WAYPOINT_SPACING_RAD)))
        out.extend(a + (b - a) * (k / count) for k in range(1, count + 1))
    return np.array(out)


def _sample_times(duration: float, dt: float) -> NDArray[np.float64]:
    """Times 0, dt, 2 dt, ... and the final instant ``duration`` (no near-duplicate at the end)."""
    times = np.arange(0.0, duration, dt)
    if times.size > 1 and duration - times[-1] < 1e-9:
        times = times[:-1]
    return np.append(times, duration) if duration > 0.0 else np.zeros(1)


def _rest_trajectory(q: NDArray[np.float64], joint_names: Sequence[str]) -> Trajectory:
    zeros = np.zeros((1, q.size))
    return Trajectory(np.zeros(1), q[None, :], zeros, zeros, tuple(joint_names))


def online_motion(
    q: NDArray[np.float64],
    qd: NDArray[np.float64],
    qdd: NDArray[np.float64],
    target_q: NDArray[np.float64] | None,
    target_qd: NDArray[np.float64],
    vel_limits: Sequence[float] | NDArray[np.float64],
    acc_limits: Sequence[float] | NDArray[np.float64],
    jerk_limits: Sequence[float] | NDArray[np.float64],
    joint_names: Sequence[str],
    dt: float,
) -> Trajectory:
    """Return a time-optimal jerk-limited motion from the current state with ruckig.

    With ``target_q`` given, the motion reaches position ``target_q`` with velocity
    ``target_qd``; with ``target_q`` None it only reaches velocity ``target_qd`` (ruckig's velocity
    interface). It ends at zero acceleration and is sampled every ``dt`` s.

    Args:
        q: current positions (dof,) rad.
        qd: current velocities (dof,) rad/s.
        qdd: current accelerations (dof,) rad/s^2.
        target_q: target positions (dof,) rad, or None for a velocity target.
        target_qd: target velocities (dof,) rad/s.
        vel_limits: (dof,) rad/s, positive.
        acc_limits: (dof,) rad/s^2, positive.
        jerk_limits: (dof,) rad/s^3, positive.
        joint_names: the dof joint names.
        dt: sampling period, s.

    Raises:
        ValueError: on invalid limits (naming the joint) or ``dt <= 0``.
        ManipulationError: when ruckig rejects the input (a non-finite state, or a target
            velocity beyond the limits). A current state beyond the limits is allowed.
    """
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0, got {dt}")
    dof = len(joint_names)
    inp = ruckig.InputParameter(dof)
    inp.max_velocity = validate_limits("velocity", vel_limits, joint_names).tolist()
    inp.max_acceleration = validate_limits("acceleration", acc_limits, joint_names).tolist()
    inp.max_jerk = validate_limits("jerk", jerk_limits, joint_names).tolist()
    inp.current_position = _state(q, dof, "q")
    inp.current_velocity = _state(qd, dof, "qd")
    inp.current_acceleration = _state(qdd, dof, "qdd")
    inp.target_velocity = _state(target_qd, dof, "target_qd")
    inp.target_acceleration = [0.0] * dof
    if target_q is None:
        inp.control_interface = ruckig.ControlInterface.Velocity
    else:
        inp.target_position = _state(target_q, dof, "target_q")
    motion = ruckig.Trajectory(dof)
    try:
        result = ruckig.Ruckig(dof).calculate(inp, motion)
    except ruckig.RuckigError as error:
        raise ManipulationError(f"ruckig rejected the motion input: {error}") from error
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise ManipulationError(f"ruckig rejected the motion input: {result}")
    return _sample_ruckig(motion, joint_names, dt)


def stop_motion(
    q: NDArray[np.float64],
    qd: NDArray[np.float64],
    qdd: NDArray[np.float64],
    vel_limits: Sequence[float] | NDArray[np.float64],
    acc_limits: Sequence[float] | NDArray[np.float64],
    jerk_limits: Sequence[float] | NDArray[np.float64],
    joint_names: Sequence[str],
    dt: float,
) -> Trajectory:
    """Return the shortest jerk-limited motion that brings the joints from (q, qd, qdd) to rest.

    Args and Raises are as for :func:`online_motion` with a zero velocity target.
    """
    zeros = np.zeros(len(joint_names))
    return online_motion(
        q, qd, qdd, None, zeros, vel_limits, acc_limits, jerk_limits, joint_names, dt
    )


def _state(values: NDArray[np.float64], dof: int, name: str) -> list[float]:
    array = np.asarray(values, dtype=np.float64).reshape(-1)
    if array.size != dof or not np.all(np.isfinite(array)):
        raise ManipulationError(f"{name}: expected {dof} finite values, got {values!r}")
    return [float(v) for v in array]


def _sample_ruckig(motion: ruckig.Trajectory, joint_names: Sequence[str], dt: float) -> Trajectory:
    times = _sample_times(float(motion.duration), dt)
    samples = [motion.at_time(float(t)) for t in times]
    return Trajectory(
        times,
        np.array([s[0] for s in samples]),
        np.array([s[1] for s in samples]),
        np.array([s[2] for s in samples]),
        tuple(joint_names),
    )
