"""Fig 2.5 of the thesis: the closed-form velocity for (n_s, n_f) = (2, 1), (2, 2), (3, 1)
on a simulated trajectory with T = 10 ms, N = 10, noisy IMU and noisy features."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from mavcore.config import ConfigModel
from mavcore.flow.imu_sim import ImuTrajectory, simulate_imu_trajectory, smooth_test_motion
from mavcore.flow.velocity import integrate_gyro, solve_velocity, station_terms

FloatArray = NDArray[np.float64]


class VelocityScenarioConfig(ConfigModel):
    """Monte-Carlo reproduction of Fig 2.5 (noise levels are ours: the thesis gives none)."""

    cases: list[tuple[int, int]] = Field(default_factory=lambda: [(2, 1), (2, 2), (3, 1)])
    extra_cases: list[tuple[int, int]] = Field(
        default_factory=lambda: [(3, 8)],
        description="(n_s, n_f) solved with the noise-weighted, bias-corrected solver too",
    )
    duration: float = 10.0
    T: float = 0.01
    N: int = 10
    seeds: int = 5
    bearing_noise_rad: float = 2e-4
    acc_noise: float = 0.02
    gyro_noise: float = 0.002
    n_points: int = 200


@dataclass
class CaseResult:
    """Estimates of one case over all seeds: ``t`` (n,), ``v_true``/``v_est`` (n, 3) in
    the current camera frame, ``status`` (n,) and the seed of each row."""

    n_s: int
    n_f: int
    weighted: bool
    t: FloatArray
    v_true: FloatArray
    v_est: FloatArray
    status: NDArray
    seed: NDArray

    @property
    def label(self) -> str:
        return f"n_s={self.n_s}, n_f={self.n_f}" + (" (weighted)" if self.weighted else "")

    def summary(self) -> dict:
        ok = self.status == "ok"
        err = np.linalg.norm(self.v_est[ok] - self.v_true[ok], axis=1)
        return {
            "case": self.label,
            "estimates": int(len(ok)),
            "ok_fraction": float(ok.mean()),
            "unobservable": int(np.sum(self.status == "unobservable")),
            "rmse_mps": float(np.sqrt(np.mean(err**2))) if len(err) else None,
            "median_mps": float(np.median(err)) if len(err) else None,
            "p90_mps": float(np.percentile(err, 90)) if len(err) else None,
        }


def _world_points(rng: np.random.Generator, n: int, traj: ImuTrajectory) -> FloatArray:
    """Features 3-8 m away from random points of the trajectory, in all directions."""
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    anchors = traj.p[rng.integers(0, len(traj.p), n)]
    return anchors + d * rng.uniform(3.0, 8.0, (n, 1))


def run_case(
    traj: ImuTrajectory,
    points: FloatArray,
    n_s: int,
    n_f: int,
    cfg: VelocityScenarioConfig,
    rng: np.random.Generator,
    weighted: bool = False,
) -> tuple[FloatArray, FloatArray, FloatArray, list[str]]:
    """Estimate at every image (every N IMU samples) once the window is full."""
    T, N = cfg.T, cfg.N
    gyro = traj.gyro + rng.normal(0, cfg.gyro_noise, traj.gyro.shape)
    acc = traj.acc + rng.normal(0, cfg.acc_noise, traj.acc.shape)
    noisy_bearings: dict[int, FloatArray] = {}

    def bearings(j: int) -> FloatArray:
        # One noisy image per frame, shared by every estimate that uses it.
        if j not in noisy_bearings:
            f, _ = traj.bearings(j, points)
            f = f + rng.normal(0, cfg.bearing_noise_rad, f.shape)
            noisy_bearings[j] = f / np.linalg.norm(f, axis=1, keepdims=True)
        return noisy_bearings[j]

    ts: list[float] = []
    vt: list[FloatArray] = []
    ve: list[FloatArray] = []
    st: list[str] = []
    n_win = n_s * N
    for k in range(n_win, len(traj.t), N):
        j = np.arange(1, n_win + 1)
        R_k_from = integrate_gyro(gyro[k - j], T)
        R_s, a_bar, stations = station_terms(R_k_from, acc[k - j], N, n_s)
        ids = rng.choice(len(points), n_f, replace=False)
        fk = bearings(k)[ids]
        fs = np.stack([bearings(k - s * N)[ids] for s in range(1, n_s + 1)])
        est = solve_velocity(
            fk,
            fs,
            R_s,
            a_bar,
            stations,
            N,
            T,
            sigma_acc=cfg.acc_noise,
            sigma_bearing=cfg.bearing_noise_rad if weighted else 0.0,
        )
        ts.append(traj.t[k])
        vt.append(traj.velocity_body(k))
        ve.append(est.velocity)
        st.append(est.status)
    return np.array(ts), np.array(vt), np.array(ve), st


def run_velocity_scenario(
    cfg: VelocityScenarioConfig | None = None, progress: Callable[[float], None] | None = None
) -> list[CaseResult]:
    """All cases over ``cfg.seeds`` random trajectories and feature sets."""
    cfg = cfg or VelocityScenarioConfig()
    plan = [(c, False) for c in cfg.cases] + [(c, True) for c in cfg.extra_cases]
    rows: dict[int, list] = {i: [] for i in range(len(plan))}
    for seed in range(cfg.seeds):
        accel, omega = smooth_test_motion(seed)
        traj = simulate_imu_trajectory(
            cfg.duration, cfg.T, accel, omega, v0=np.array([0.5, -0.2, 0.1])
        )
        points = _world_points(np.random.default_rng(1000 + seed), cfg.n_points, traj)
        for i, ((n_s, n_f), weighted) in enumerate(plan):
            rng = np.random.default_rng([seed, n_s, n_f, int(weighted)])
            rows[i].append((seed, *run_case(traj, points, n_s, n_f, cfg, rng, weighted)))
        if progress is not None:
            progress((seed + 1) / cfg.seeds)
    results = []
    for i, ((n_s, n_f), weighted) in enumerate(plan):
        parts = rows[i]
        results.append(
            CaseResult(
                n_s,
                n_f,
                weighted,
                np.concatenate([p[1] for p in parts]),
                np.concatenate([p[2] for p in parts]),
                np.concatenate([p[3] for p in parts]),
                np.concatenate([np.array(p[4]) for p in parts]),
                np.concatenate([np.full(len(p[1]), p[0]) for p in parts]),
            )
        )
    return results
