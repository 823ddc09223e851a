"""Smooth trajectories through waypoints: one fifth-order polynomial per segment (thesis
3.5.2, after its reference [76]), joined with equal position, velocity and acceleration
(C2) at every waypoint, speed at most ``v_max``.

Per axis a segment of duration T is ``p(s) = c0 + c1 s + ... + c5 s^5`` on s in [0, T],
fixed by its end states (p, v, a): a quintic Hermite segment. Consecutive segments share
the state of their common waypoint, which makes the whole trajectory C2. The states:

- the first waypoint carries the vehicle's current (p, v, a), so a replanned trajectory
  continues the one being flown without a jump; the last one is at rest;
- an inner waypoint gets the velocity along the bisector of its two segments with speed
  ``v_cruise (1 + cos turn) / 2`` (full speed straight on, half at a right angle, zero
  for a U-turn) and zero acceleration.

We tried the coupled alternative first (inner velocities and accelerations minimizing the
integrated squared jerk, one linear system): with per-segment time stretching to respect
``v_max`` it diverged on sharp grid paths (a stretched segment makes its neighbours
overshoot). The Hermite segments are independent, so each is stretched alone until its
sampled peak speed is below ``v_max`` (``peak`` falls with the duration).

Timing: each segment first gets ``length / v_cruise`` (``v_cruise = 0.95 v_max``), which
is its mean speed unless the stretch slows it. ``v_min`` (the thesis' minimum velocity)
bounds the inner segments' mean speed from below: :attr:`QuinticTrajectory.min_cruise`
reports it, and :meth:`QuinticTrajectory.through` refuses a ``v_min`` above ``v_cruise``
and raises when the stretch for ``v_max`` slowed an inner segment below ``v_min`` (a
segment ending near rest at sharp turns keeps about half of ``v_max`` as mean speed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

# Samples per segment for the speed check; the peak between samples is within a fraction
# of a percent for these smooth segments, and TARGET keeps that below v_max.
_SPEED_SAMPLES = 16
_SPEED_TARGET = 0.97
_CRUISE = 0.95  # cruise speed as a fraction of v_max


def _coefficients(ends: FloatArray, T: FloatArray) -> FloatArray:
    """(m, 6, 3): per segment and axis, c0..c5 from the end states ``ends`` (m, 6, 3) =
    [p0, v0, a0, p1, v1, a1] in closed form: c0..c2 from the start state, c3..c5 from the
    residuals of the three end conditions r0 = p1 - p0 - v0 T - a0 T^2/2,
    r1 = v1 - v0 - a0 T, r2 = a1 - a0. (Written out instead of as 6 x 6 maps times the
    states: the fit runs this once per stretching round, and the maps cost 3x more.)"""
    p0, v0, a0, p1, v1, a1 = (ends[:, k] for k in range(6))
    t = T[:, None]
    r0 = p1 - p0 - v0 * t - 0.5 * a0 * t**2
    r1 = v1 - v0 - a0 * t
    r2 = a1 - a0
    C = np.empty((len(T), 6, 3))
    C[:, 0], C[:, 1], C[:, 2] = p0, v0, 0.5 * a0
    C[:, 3] = 10 * r0 / t**3 - 4 * r1 / t**2 + 0.5 * r2 / t
    C[:, 4] = -15 * r0 / t**4 + 7 * r1 / t**3 - r2 / t**2
    C[:, 5] = 6 * r0 / t**5 - 3 * r1 / t**4 + 0.5 * r2 / t**3
    return C


@dataclass
class QuinticTrajectory:
    """Piecewise quintic in time: ``coeffs`` (m, 6, 3) per segment, ``knots`` (m+1,)
    absolute times, ``waypoints`` (m+1, 3) the positions it passes at the knots."""

    coeffs: FloatArray
    knots: FloatArray
    waypoints: FloatArray
    v_max: float
    v_min: float = 0.0
    c2_start: bool = True  # False when the start acceleration had to be dropped

    @classmethod
    def through(
        cls,
        waypoints: ArrayLike,
        v_max: float,
        v_min: float = 0.0,
        start_velocity: ArrayLike = (0.0, 0.0, 0.0),
        start_acceleration: ArrayLike = (0.0, 0.0, 0.0),
        t0: float = 0.0,
        rounds: int = 12,
    ) -> QuinticTrajectory:
        """C2 quintic trajectory through ``waypoints`` (n, 3), from the given start
        velocity and acceleration to rest at the last waypoint, within ``v_max``."""
        P = np.asarray(waypoints, dtype=float)
        if P.ndim != 2 or P.shape[1] != 3 or len(P) < 2:
            raise ValueError(f"waypoints must be an (n >= 2, 3) array, got shape {P.shape}")
        if not np.isfinite(P).all():
            raise ValueError("waypoints must be finite")
        v_cruise = _CRUISE * v_max
        if not v_max > 0 or not 0 <= v_min <= v_cruise:
            raise ValueError(
                f"need v_max > 0 and 0 <= v_min <= {_CRUISE} v_max, got {v_min}, {v_max}"
            )
        keep = np.ones(len(P), bool)  # drop repeated points: a zero-length segment has no time
        keep[1:] = np.linalg.norm(np.diff(P, axis=0), axis=1) > 1e-9
        P = P[keep]
        if len(P) < 2:
            raise ValueError("waypoints must span a non-zero distance")
        v0 = np.asarray(start_velocity, float).reshape(3)
        a0 = np.asarray(start_acceleration, float).reshape(3)
        speed0 = np.linalg.norm(v0)
        if speed0 > v_cruise:  # never start above the limit we then promise
            v0 = v0 * (v_cruise / speed0)
        D = np.diff(P, axis=0)
        L = np.linalg.norm(D, axis=1)
        U = D / L[:, None]
        V = np.zeros((len(P), 3))
        A = np.zeros((len(P), 3))
        V[0], A[0] = v0, a0
        if len(P) > 2:
            cos_turn = np.einsum("ij,ij->i", U[:-1], U[1:])
            bis = U[:-1] + U[1:]
            norm = np.linalg.norm(bis, axis=1)
            ok = norm > 1e-9
            bis[ok] /= norm[ok, None]
            V[1:-1] = bis * (v_cruise * 0.5 * (1.0 + cos_turn))[:, None]
        ends = np.empty((len(P) - 1, 6, 3))  # per segment [p0, v0, a0, p1, v1, a1]
        ends[:, 0], ends[:, 1], ends[:, 2] = P[:-1], V[:-1], A[:-1]
        ends[:, 3], ends[:, 4], ends[:, 5] = P[1:], V[1:], A[1:]
        T = L / v_cruise
        T_cap = 100.0 * T
        for _ in range(rounds):
            coeffs = _coefficients(ends, T)
            over = _segment_peak_speeds(coeffs, T) / (_SPEED_TARGET * v_max)
            if over.max() <= 1.0 or np.any(T > T_cap):  # done, or stretching does not help
                break
            # 5 % beyond the ratio: the peak approaches its limit from above, so the exact
            # ratio would converge only asymptotically.
            T = T * np.where(over > 1.0, 1.05 * over, 1.0)
        if over.max() > 1.0:
            if np.any(a0):
                # A start acceleration grows the first segment's speed with its duration,
                # so stretching cannot always bring it under v_max: restart from the
                # velocity alone (a C1 splice; the actuator lag smooths the step).
                out = cls.through(P, v_max, v_min, v0, np.zeros(3), t0, rounds)
                out.c2_start = False
                return out
            raise ValueError("could not time the trajectory within v_max")
        knots = t0 + np.concatenate([[0.0], np.cumsum(T)])
        out = cls(coeffs, knots, P, float(v_max), float(v_min))
        if out.min_cruise < v_min - 1e-9:
            # Stretching for v_max slowed an inner segment below v_min: the two limits
            # cannot both hold on these waypoints (sharp turns end a segment near rest).
            raise ValueError(
                f"could not time the trajectory within v_min = {v_min:g} m/s: an inner "
                f"segment's mean speed is {out.min_cruise:.3f} m/s under v_max = {v_max:g}"
            )
        return out

    # ------------------------------------------------------------------ evaluation
    @property
    def t0(self) -> float:
        return float(self.knots[0])

    @property
    def end_time(self) -> float:
        return float(self.knots[-1])

    @property
    def duration(self) -> float:
        return float(self.knots[-1] - self.knots[0])

    @property
    def goal(self) -> FloatArray:
        return self.waypoints[-1].copy()

    def sample(self, t: ArrayLike, order: int = 0) -> FloatArray:
        """Derivative ``order`` (0 position ... 3 jerk) at times ``t`` (clamped to the
        trajectory; (3,) for a scalar time, (N, 3) otherwise)."""
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        ts = np.clip(ts, self.knots[0], self.knots[-1])
        seg = np.clip(np.searchsorted(self.knots, ts, side="right") - 1, 0, len(self.coeffs) - 1)
        s = ts - self.knots[seg]
        c = self.coeffs[seg]  # (N, 6, 3)
        out = np.zeros((len(ts), 3))
        for k in range(5, order - 1, -1):  # Horner on the differentiated polynomial
            factor = np.prod(np.arange(k - order + 1, k + 1)) if order else 1.0
            out = out * s[:, None] + factor * c[:, k]
        return out[0] if np.ndim(t) == 0 else out

    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(p, v, a) at time t."""
        return self.sample(t, 0), self.sample(t, 1), self.sample(t, 2)

    def times(self, step: float) -> FloatArray:
        n = max(int(np.ceil(self.duration / step)), 1)
        return np.linspace(self.knots[0], self.knots[-1], n + 1)

    def length(self, step: float = 0.01) -> float:
        p = self.sample(self.times(step))
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())

    @property
    def min_cruise(self) -> float:
        """Lowest mean speed of the inner segments (inf with fewer than three segments)."""
        T = np.diff(self.knots)
        L = np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1)
        return float((L[1:-1] / T[1:-1]).min()) if len(T) > 2 else float("inf")


def _segment_peak_speeds(coeffs: FloatArray, T: FloatArray) -> FloatArray:
    """Per segment, the largest speed over _SPEED_SAMPLES evenly spaced times."""
    # v(u T) = sum_k k c_k T^(k-1) u^(k-1): scale the coefficients, then one matmul.
    scaled = coeffs[:, 1:] * (_K * T[:, None] ** (_K - 1))[:, :, None]  # (m, 5, 3)
    vel = _U_POWERS @ scaled  # (m, S, 3)
    return np.sqrt((vel**2).sum(axis=2).max(axis=1))


_K = np.arange(1, 6, dtype=float)
_U_POWERS = np.linspace(0.0, 1.0, _SPEED_SAMPLES)[:, None] ** (_K - 1)  # (S, 5)
