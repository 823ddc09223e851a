"""Closed-loop simulation of the IBVS grasping system (2.9, Fig 2.15): the planar
vehicle integrated at the attitude-loop rate (1 kHz), the cylinder measured at the vision
rate (65 Hz) with optional delay and noise, mapped to the virtual plane by (2.54) with the
IMU pitch, filtered for v and v̇, and fed to the IBVS law (2.52)-(2.53)."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from numpy.typing import NDArray

from mavcore.config import ConfigModel
from mavcore.servo.control import ServoGains, attitude_moment, ibvs_command
from mavcore.servo.dynamics import PlanarQuadrotor
from mavcore.servo.flatness import FlatState, flat_to_inputs
from mavcore.servo.geometry import (
    CylinderGeometry,
    OutsideValidSetError,
    measured_from_virtual,
    virtual_from_measured,
)
from mavcore.servo.minsnap import PiecewisePolynomial

FloatArray = NDArray[np.float64]

# (t, r_rel (2,), theta) -> measured calibrated coordinates (2,) or None when lost.
Measure = Callable[[float, FloatArray, float], Optional[FloatArray]]
# t -> target position (2,) and velocity (2,) in the world.
TargetMotion = Callable[[float], tuple[FloatArray, FloatArray]]


class SimulationConfig(ConfigModel):
    """Loop rates, sensing imperfections and the feature filter of a closed-loop run."""

    vision_rate: float = 65.0  # Hz, camera + tracker
    attitude_rate: float = 1000.0  # Hz, onboard attitude loop and integration step
    delay: float = 0.0  # s, from exposure to the controller
    noise: float = 0.0  # std of the measured calibrated coordinates
    seed: int = 0
    # α-β filter of the feature modes s = (v1 + v2)/2 (mostly x) and d = (v1 - v2)/2 (range:
    # d ≈ R_t / z, so its noise is amplified ~z^2/R_t into z and needs heavier smoothing).
    filter_alpha: tuple[float, float] = (0.7, 0.7)  # position gains (s, d)
    filter_beta: tuple[float, float] = (0.3, 0.3)  # rate gains (s, d)
    max_lost: int = 10  # consecutive lost frames before the run is declared failed


@dataclass
class SimulationResult:
    """Logs at the vision rate (k index) and summary metrics."""

    t: FloatArray  # (K,)
    r: FloatArray  # (K, 2) true position relative to the target
    r_world: FloatArray  # (K, 2)
    theta: FloatArray  # (K,)
    v: FloatArray  # (K, 2) true virtual coordinates Γ(r)
    v_est: FloatArray  # (K, 2) filtered estimate used by the controller
    v_d: FloatArray  # (K, 2)
    v_dot: FloatArray  # (K, 2) true
    v_dot_d: FloatArray  # (K, 2)
    r_vision: FloatArray  # (K, 2) Γ^-1(v_est): the vision estimate of the position
    r_d: FloatArray  # (K, 2) Γ^-1(v_d)
    theta_c: FloatArray  # (K,)
    thrust: FloatArray  # (K,)
    failed: str = ""  # reason the run stopped early ('' when it ran to the end)

    @property
    def converged(self) -> bool:
        return not self.failed

    def metrics(self, skip: float = 0.0) -> dict[str, float]:
        """Tracking RMSE in the image and in Cartesian space (after ``skip`` seconds), the
        final image error and the peak pitch."""
        keep = self.t >= self.t[0] + skip
        if not np.any(keep):  # the run stopped before ``skip``: score what there is
            keep = np.ones_like(self.t, dtype=bool)
        ev = self.v[keep] - self.v_d[keep]
        er = self.r[keep] - self.r_d[keep]
        return {
            "image_rmse": float(np.sqrt(np.mean(np.sum(ev**2, axis=1) / 2))),
            "image_rmse_v1": float(np.sqrt(np.mean(ev[:, 0] ** 2))),
            "image_rmse_v2": float(np.sqrt(np.mean(ev[:, 1] ** 2))),
            "x_rmse": float(np.sqrt(np.mean(er[:, 0] ** 2))),
            "z_rmse": float(np.sqrt(np.mean(er[:, 1] ** 2))),
            "vision_position_rmse": float(
                np.sqrt(np.mean(np.sum((self.r_vision[keep] - self.r[keep]) ** 2, axis=1)))
            ),
            "final_image_error": float(np.linalg.norm(self.v[-1] - self.v_d[-1])),
            "peak_pitch_deg": float(np.degrees(np.max(np.abs(self.theta)))),
            "duration": float(self.t[-1] - self.t[0]),
        }


MODES = np.array([[0.5, 0.5], [0.5, -0.5]])  # v -> (s, d)
MODES_INV = np.linalg.inv(MODES)


def alpha_beta_gains(noise: float, accel: float, dt: float) -> tuple[float, float]:
    """Steady-state Kalman gains of an α-β filter (Kalata): measurement noise std ``noise``,
    white acceleration std ``accel`` of the tracked signal, sample time ``dt``."""
    if noise <= 0:
        return 0.7, 0.3
    lam = accel * dt * dt / noise  # tracking index
    r = (4 + lam - np.sqrt(8 * lam + lam * lam)) / 4
    alpha = 1 - r * r
    beta = 2 * (2 - alpha) - 4 * np.sqrt(1 - alpha)
    return float(alpha), float(beta)


def filter_for_noise(
    config: SimulationConfig, accel: tuple[float, float] = (5.0, 0.2)
) -> SimulationConfig:
    """``config`` with α-β gains of the (s, d) modes tuned to its noise; ``accel`` is the
    expected acceleration std of each mode (image units/s^2; d moves slowly)."""
    dt = 1.0 / config.vision_rate
    noise = config.noise / np.sqrt(2)  # std of a half-sum / half-difference of two edges
    gs = [alpha_beta_gains(noise, a, dt) for a in accel]
    return config.model_copy(
        update={"filter_alpha": (gs[0][0], gs[1][0]), "filter_beta": (gs[0][1], gs[1][1])}
    )


def geometric_measure(geometry: CylinderGeometry, noise: float = 0.0, seed: int = 0) -> Measure:
    """Measured edges of the pitched camera from the exact geometry: (2.28) then the inverse
    of (2.54), plus Gaussian noise of std ``noise`` (calibrated units)."""
    rng = np.random.default_rng(seed)

    def measure(t: float, r_rel: FloatArray, theta: float) -> FloatArray | None:
        vm = measured_from_virtual(geometry.gamma(r_rel) / geometry.focal, theta)
        return vm + rng.normal(0.0, noise, 2) if noise > 0 else vm

    return measure


def _with_noise(measure: Measure, noise: float, seed: int) -> Measure:
    """``measure`` with Gaussian noise of std ``noise`` added to every returned edge pair."""
    rng = np.random.default_rng(seed)

    def noisy(t: float, r_rel: FloatArray, theta: float) -> FloatArray | None:
        vm = measure(t, r_rel, theta)
        return None if vm is None else vm + rng.normal(0.0, noise, 2)

    return noisy


def static_target(t: float) -> tuple[FloatArray, FloatArray]:
    return np.zeros(2), np.zeros(2)


def simulate(
    geometry: CylinderGeometry,
    vehicle: PlanarQuadrotor,
    gains: ServoGains,
    trajectory: PiecewisePolynomial,
    config: SimulationConfig | None = None,
    initial_image_error: FloatArray | float = 0.0,
    duration: float | None = None,
    measure: Measure | None = None,
    target: TargetMotion = static_target,
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """Fly the desired image trajectory v_d(t) in closed loop.

    The vehicle starts at rest at Γ^-1(v_d(0) + e_0) (hovering attitude), so the initial
    image error is ``initial_image_error`` in each coordinate (Fig 2.16). ``measure``
    defaults to :func:`geometric_measure` with the configured noise; pass a tracker-based one
    to put real image processing in the loop (the configured noise is then added on top of
    what it returns). The run stops early (``failed`` set) if the
    vehicle leaves S or the features are lost for ``max_lost`` frames."""
    cfg = config or SimulationConfig()
    if cfg.vision_rate <= 0 or cfg.attitude_rate < cfg.vision_rate:
        raise ValueError("need attitude_rate >= vision_rate > 0")
    if cfg.delay < 0 or cfg.noise < 0:
        raise ValueError("delay and noise must be >= 0")
    if measure is None:
        measure = geometric_measure(geometry, cfg.noise, cfg.seed)
    elif cfg.noise > 0:
        measure = _with_noise(measure, cfg.noise, cfg.seed)
    T_end = trajectory.times[-1] if duration is None else trajectory.times[0] + duration
    dt = 1.0 / cfg.attitude_rate
    t = float(trajectory.times[0])
    vd0 = trajectory.evaluate(t)[0]
    r0 = geometry.gamma_inv(vd0 + np.broadcast_to(np.asarray(initial_image_error, float), (2,)))
    p0, _ = target(t)
    state = np.array([*(r0 + p0), 0.0, 0.0, 0.0, 0.0])  # x, z, θ, ẋ, ż, θ̇ in the world

    def desired(tq: float) -> tuple[FloatArray, FlatState]:
        d = trajectory.derivatives(min(tq, trajectory.times[-1]))
        return d[0], flat_to_inputs(geometry, vehicle, d)

    # Feature filter state: v̂, v̂̇ (α-β with the planned image acceleration as input).
    v_hat = vd0.copy() + np.asarray(initial_image_error, float)
    vdot_hat = np.zeros(2)
    initialised = False
    alpha, beta = np.asarray(cfg.filter_alpha, float), np.asarray(cfg.filter_beta, float)
    queue: deque[tuple[float, FloatArray | None, float]] = deque()
    t_vision = t
    t_filter = t
    lost = 0
    cmd = None
    theta_ff = (0.0, 0.0, 0.0)
    logs: dict[str, list] = {k: [] for k in SimulationResult.__dataclass_fields__ if k != "failed"}
    failed = ""
    step = 0
    n_steps = int(round((T_end - t) / dt))
    while step <= n_steps:
        t = float(trajectory.times[0] + step * dt)
        p_tgt, pdot_tgt = target(t)
        r_rel = state[:2] - p_tgt
        if not geometry.in_valid_set(r_rel):
            failed = f"left the valid set S at t={t:.2f} s (x={r_rel[0]:.3f}, z={r_rel[1]:.3f})"
            break
        if t >= t_vision - 1e-12:
            t_vision += 1.0 / cfg.vision_rate
            # Exposure now, with the IMU pitch of this instant; delivered after the delay.
            queue.append((t + cfg.delay, measure(t, r_rel, float(state[2])), float(state[2])))
            update = False
            while queue and queue[0][0] <= t + 1e-12:
                t_arrive, vm, pitch = queue.popleft()
                t_capture = t_arrive - cfg.delay
                d_cap, _ = desired(t_capture)
                h = t_capture - t_filter
                v_pred = v_hat + vdot_hat * h + 0.5 * d_cap[2] * h * h
                vdot_pred = vdot_hat + d_cap[2] * h
                t_filter = t_capture
                if vm is None:
                    lost += 1
                    v_hat, vdot_hat = v_pred, vdot_pred
                    continue
                lost = 0
                meas = virtual_from_measured(vm, pitch) * geometry.focal  # (2.54)
                if not initialised:  # first frame: take the measurement, rate unknown (0)
                    v_hat, vdot_hat, initialised = meas, np.zeros(2), True
                else:
                    resid = MODES @ (meas - v_pred)
                    v_hat = v_pred + MODES_INV @ (alpha * resid)
                    vdot_hat = vdot_pred + MODES_INV @ (beta / h * resid)
                update = True
            if lost >= cfg.max_lost:
                failed = f"cylinder lost for {lost} frames at t={t:.2f} s"
                break
            d_now, flat_now = desired(t)
            if update or cmd is None:
                try:
                    cmd = ibvs_command(
                        geometry,
                        vehicle,
                        gains,
                        v_hat,
                        vdot_hat,
                        d_now[0],
                        d_now[1],
                        d_now[2],
                        float(state[2]),
                    )
                except (OutsideValidSetError, ValueError) as exc:
                    failed = f"controller failed at t={t:.2f} s: {exc}"
                    break
                theta_ff = (
                    cmd.theta_c,
                    float(flat_now.theta_dot[0]),
                    float(flat_now.theta_ddot[0]),
                )
            v_true = geometry.gamma(r_rel)
            vdot_true = geometry.jacobian(r_rel) @ (state[3:5] - pdot_tgt)
            try:
                r_vis = geometry.gamma_inv(v_hat)
            except OutsideValidSetError:
                r_vis = np.full(2, np.nan)
            for key, val in (
                ("t", t),
                ("r", r_rel),
                ("r_world", state[:2].copy()),
                ("theta", state[2]),
                ("v", v_true),
                ("v_est", v_hat.copy()),
                ("v_d", d_now[0]),
                ("v_dot", vdot_true),
                ("v_dot_d", d_now[1]),
                ("r_vision", r_vis),
                ("r_d", geometry.gamma_inv(d_now[0])),
                ("theta_c", cmd.theta_c),
                ("thrust", cmd.thrust_at(state[2])),
            ):
                logs[key].append(np.array(val, dtype=float))
            if progress is not None:
                progress(t)
        # Attitude loop (2.46) and thrust (2.51) at the current pitch, held over one step.
        if cmd is None:
            raise RuntimeError("no position command before the first attitude step")
        thrust = cmd.thrust_at(state[2])
        moment = attitude_moment(gains, vehicle.inertia, state[2], state[5], *theta_ff)
        state = _rk4(vehicle, state, thrust, moment, dt)
        step += 1
    arrays = {k: np.array(v) for k, v in logs.items()}
    return SimulationResult(**arrays, failed=failed)


def _rk4(vehicle: PlanarQuadrotor, s: FloatArray, f: float, M: float, h: float) -> FloatArray:
    k1 = vehicle.derivative(s, f, M)
    k2 = vehicle.derivative(s + 0.5 * h * k1, f, M)
    k3 = vehicle.derivative(s + 0.5 * h * k2, f, M)
    k4 = vehicle.derivative(s + h * k3, f, M)
    return s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


__all__ = [
    "SimulationConfig",
    "SimulationResult",
    "simulate",
    "geometric_measure",
    "static_target",
    "alpha_beta_gains",
    "filter_for_noise",
]
