"""True motions of the fusion scenarios (thesis 4.4): a 3D circle under three time laws."""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.fusion.models import GroundTruth

FloatArray = NDArray[np.float64]
TimeLaw = Literal["trapezoidal", "cubic", "quintic"]
TIME_LAWS: tuple[TimeLaw, ...] = ("trapezoidal", "cubic", "quintic")


def time_law(
    kind: TimeLaw, tau: ArrayLike, accel_fraction: float = 0.25
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Path parameter s(tau) in [0, 1] and its first two derivatives w.r.t. tau in [0, 1].

    - ``trapezoidal``: constant acceleration for ``accel_fraction`` of the time, cruise,
      constant deceleration (trapezoidal velocity profile);
    - ``cubic``: 3 tau^2 - 2 tau^3 (rest to rest, zero end velocities);
    - ``quintic``: 10 tau^3 - 15 tau^4 + 6 tau^5 (zero end velocities and accelerations).
    """
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    if kind == "cubic":
        return 3 * t**2 - 2 * t**3, 6 * t - 6 * t**2, 6 - 12 * t
    if kind == "quintic":
        return (
            10 * t**3 - 15 * t**4 + 6 * t**5,
            30 * t**2 - 60 * t**3 + 30 * t**4,
            60 * t - 180 * t**2 + 120 * t**3,
        )
    if kind == "trapezoidal":
        ta = float(accel_fraction)
        if not 0 < ta <= 0.5:
            raise ValueError(f"accel_fraction must be in (0, 0.5], got {ta}")
        vmax = 1.0 / (1.0 - ta)  # area of the trapezoid is 1
        acc = vmax / ta
        up, down = t < ta, t > 1 - ta
        s = np.where(
            up,
            0.5 * acc * t**2,
            np.where(down, 1 - 0.5 * acc * (1 - t) ** 2, 0.5 * acc * ta**2 + vmax * (t - ta)),
        )
        ds = np.where(up, acc * t, np.where(down, acc * (1 - t), vmax))
        dds = np.where(up, acc, np.where(down, -acc, 0.0))
        return s, ds, dds
    raise ValueError(f"unknown time law {kind!r}: use one of {TIME_LAWS}")


def circle_motion(
    law: TimeLaw,
    duration: float,
    dt: float,
    radius: float = 1.5,
    tilt: float = np.pi / 9,
    euler: ArrayLike = (0.0, 0.0, 0.0),
) -> GroundTruth:
    """One lap of a circle of ``radius`` in a plane tilted by ``tilt`` about the x axis (a
    3D circle), from rest to rest in ``duration`` seconds, sampled every ``dt``; starts at
    the origin; constant attitude ``euler`` (roll, pitch, yaw)."""
    if duration <= 0 or dt <= 0:
        raise ValueError(f"duration and dt must be positive, got {duration}, {dt}")
    n = int(round(duration / dt))
    t = np.arange(n + 1, dtype=np.float64) * dt
    s, ds, dds = time_law(law, t / duration)
    ds, dds = ds / duration, dds / duration**2  # derivatives w.r.t. time
    u = np.array([1.0, 0.0, 0.0])
    w = np.array([0.0, np.cos(tilt), np.sin(tilt)])
    ang = 2 * np.pi * s
    c, sn = np.cos(ang)[:, None], np.sin(ang)[:, None]
    pos = radius * ((c - 1.0) * u + sn * w)
    om, al = (2 * np.pi * ds)[:, None], (2 * np.pi * dds)[:, None]
    tangent = -sn * u + c * w
    normal = c * u + sn * w
    acc = radius * (al * tangent - om**2 * normal)
    eul = np.broadcast_to(np.asarray(euler, dtype=float), (n + 1, 3)).copy()
    return GroundTruth(t=t, position=pos, acceleration=acc, euler=eul)
