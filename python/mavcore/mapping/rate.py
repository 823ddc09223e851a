"""Time sampling of the map updates, thesis (3.13)-(3.14)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.geometry import scipy_rotation
from mavcore.mapping.config import RateConfig


def mean_speeds(timestamps: ArrayLike, poses: ArrayLike, k: int) -> tuple[float, float]:
    """(3.14): mean linear speed v (m/s) and angular speed omega (rad/s) over the last k
    steps of ``poses`` (N, 4, 4) at ``timestamps`` (N,). Fewer than two poses: at rest."""
    t = np.asarray(timestamps, dtype=float).reshape(-1)
    T = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
    if len(t) != len(T):
        raise ValueError(f"{len(t)} timestamps for {len(T)} poses")
    if len(t) < 2:
        return 0.0, 0.0
    t, T = t[-(k + 1) :], T[-(k + 1) :]
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise ValueError("timestamps must be strictly increasing")
    step = np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1)
    # theta_{i-1}^i: angle of the relative rotation R_{i-1}^T R_i (axis-angle).
    relative = np.einsum("nji,njk->nik", T[:-1, :3, :3], T[1:, :3, :3])
    theta = scipy_rotation().from_matrix(relative).magnitude()
    return float(np.mean(step / dt)), float(np.mean(theta / dt))


def update_rate(v: float, omega: float, config: RateConfig | None = None) -> float:
    """(3.13) map update frequency F (Hz) for mean speeds v, omega, within [F_min, F_max]."""
    c = config or RateConfig()
    if v < 0 or omega < 0:
        raise ValueError(f"speeds must be >= 0, got v={v}, omega={omega}")
    motion = min(1.0, max(v / c.v_max, omega / c.w_max))
    if c.law == "as_printed":
        return c.f_max - (c.f_max - c.f_min) * motion
    return c.f_min + (c.f_max - c.f_min) * motion


def select_frames(
    timestamps: ArrayLike, poses: ArrayLike, config: RateConfig | None = None
) -> NDArray[np.int64]:
    """Indices of the frames taken into the map: at each frame the rate F of (3.13) from
    the last k poses adds F dt to a phase; a frame is taken when the phase reaches 1, so
    the taken frames come at F on average (at most the input rate). The first is taken."""
    c = config or RateConfig()
    t = np.asarray(timestamps, dtype=float).reshape(-1)
    T = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
    if len(t) != len(T):
        raise ValueError(f"{len(t)} timestamps for {len(T)} poses")
    if not c.enabled:
        return np.arange(len(t))
    taken: list[int] = []
    phase = 1.0
    for i in range(len(t)):
        if i > 0:
            v, w = mean_speeds(t[max(0, i - c.k) : i + 1], T[max(0, i - c.k) : i + 1], c.k)
            phase += update_rate(v, w, c) * (t[i] - t[i - 1])
        if phase >= 1.0 - 1e-9:
            taken.append(i)
            phase = min(phase - 1.0, 1.0)  # never bank more than one frame
    return np.array(taken, dtype=np.int64)
