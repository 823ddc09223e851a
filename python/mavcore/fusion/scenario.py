"""The simulations of thesis 4.4: Monte-Carlo runs of vision-only, Pareto and SC-KF on a
3D circle under three time laws; Tables 4.1-4.4 and Figures 4.2-4.7.

Every method sees the same data and the same knowledge of the noise: the exact
acceleration-error moments evaluated at the measured attitude and specific force, the
visual variance sigma_V^2(d) of every frame and its bias E{w_V}.

SC-KF variants (both honest, both reported):

- ``sckf``: the thesis' set-up, the visual bias an augmented constant state estimated
  online from a zero-mean prior of std ``sckf_bias_prior_std``. Its default, 0.3 mm =
  |E{w_V}|, is the prior whose second moment equals the true bias squared; the result is
  sensitive to this choice, so :func:`sckf_prior_table` sweeps it (0.1-3 mm);
- ``sckf_known``: the filter is told E{w_V} (prior mean = the true bias, std 1e-5 m), the
  same knowledge the Pareto estimator uses in P1.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from mavcore.config import ConfigModel
from mavcore.fusion.models import (
    ImuNoise,
    Measurements,
    VisionNoise,
    simulate_measurements,
)
from mavcore.fusion.runner import Estimate, error_norms, run_pareto, run_sckf, vision_only
from mavcore.fusion.trajectories import TIME_LAWS, TimeLaw, circle_motion

FloatArray = NDArray[np.float64]
Mode = Literal["sync", "async"]

METHOD_LABELS = {
    "vision": "Vision only",
    "pareto": "Pareto (proposed)",
    "pareto_grid": "Pareto, rho grid search",
    "sckf": "SC-KF, bias estimated",
    "sckf_known": "SC-KF, bias mean known",
    "vision_debiased": "Vision minus known bias (reference)",
}
SCKF_PRIOR_LAW: TimeLaw = "cubic"
SCKF_PRIOR_STDS_M = (1e-4, 3e-4, 1e-3, 3e-3)
LAW_LABELS = {"trapezoidal": "Trapez. velocity", "cubic": "Cubic poly", "quintic": "5th order poly"}


class FusionScenarioConfig(ConfigModel):
    """Parameters of one fusion scenario (defaults: the thesis' synchronous case).

    The thesis gives the noise, rates, attitudes and the 30 s duration; it does not give
    the circle's size, its plane or the observed target, so radius 1.5 m, a plane tilted by
    20 deg, the target at (1.5, 3, 0) m (d from 2.8 to 5.7 m) and the bias E{w_V} on
    every axis are this implementation's choices.
    """

    mode: Mode = "sync"
    duration_s: float = Field(30.0, gt=0, description="time of one lap of the circle")
    dt_imu: float = Field(0.1, gt=0, description="IMU period T_i (s)")
    dt_vision: float = Field(0.1, gt=0, description="vision period T_V = N T_i (s)")
    sigma_acc: float = Field(0.2, ge=0, description="accelerometer noise std per body axis (m/s^2)")
    sigma_euler: tuple[float, float, float] = Field(
        (0.02, 0.03, 0.01), description="roll, pitch, yaw noise std (rad)"
    )
    euler: tuple[float, float, float] = Field(
        (0.0, np.pi / 6, 0.0), description="constant attitude (rad)"
    )
    sigma_v_min: float = Field(1e-3, ge=0, description="visual noise std at d_min (m)")
    sigma_v_max: float = Field(4e-3, ge=0, description="visual noise std at d_max (m)")
    vision_bias: float = Field(3e-4, description="visual displacement bias E{w_V}, every axis (m)")
    radius: float = Field(1.5, gt=0, description="circle radius (m)")
    tilt: float = Field(np.pi / 9, description="tilt of the circle's plane about x (rad)")
    target: tuple[float, float, float] = Field(
        (1.5, 3.0, 0.0), description="observed point, sets d (m)"
    )
    runs: int = Field(50, ge=1, description="Monte-Carlo runs per time law")
    seed: int = Field(0, ge=0)
    dropout: float = Field(
        0.0, ge=0, lt=1, description="probability of a missing visual displacement"
    )
    rho_step: float = Field(0.01, gt=0, le=1, description="T_rho of the thesis' knee search")
    sckf_bias_prior_std: float = Field(
        3e-4, gt=0, description="SC-KF bias prior std when estimated: |E{w_V}| (m)"
    )
    sckf_known_bias_std: float = Field(
        1e-5, gt=0, description="SC-KF bias prior std when known (m)"
    )
    sckf_velocity_std: float = Field(
        1e-3, gt=0, description="SC-KF initial velocity std: starts at rest (m/s)"
    )

    @classmethod
    def preset(cls, mode: Mode) -> FusionScenarioConfig:
        """The thesis' synchronous (Fig. 4.3) or asynchronous (Fig. 4.4) parameters."""
        if mode == "sync":
            return cls()
        if mode == "async":
            return cls(
                mode="async",
                dt_imu=0.01,
                sigma_acc=0.3,
                euler=(-np.pi / 4, np.pi / 8, -np.pi / 6),
                sigma_v_min=1e-4,
                sigma_v_max=4e-4,
            )
        raise ValueError(f"unknown mode {mode!r}: use 'sync' or 'async'")

    @property
    def samples_per_frame(self) -> int:
        n = self.dt_vision / self.dt_imu
        if abs(n - round(n)) > 1e-9 or round(n) < 1:
            raise ValueError(
                f"T_V = {self.dt_vision} is not a whole multiple of T_i = {self.dt_imu}"
            )
        return int(round(n))


@dataclass
class LawResult:
    """Outcome of the Monte-Carlo runs of one time law."""

    law: TimeLaw
    t_frames: FloatArray  # (M + 1,)
    truth_frames: FloatArray  # (M + 1, 3)
    mean_error: dict[str, FloatArray]  # method -> (runs,) time-averaged error norm
    error_norm: dict[str, FloatArray]  # method -> (runs, M + 1)
    first_run_positions: dict[str, FloatArray]  # method -> (M + 1, 3)
    beta: FloatArray  # (runs, M, 3) Pareto weights
    sckf_bias: FloatArray  # (runs, M, 3) SC-KF bias estimates (estimated variant)
    knee_agreement: float  # max |beta_exact - beta_grid|
    knee_example: tuple[float, float, float, float]  # (s_V, b_V, eta_a, gamma) of one step, x axis


@dataclass
class ScenarioResult:
    config: FusionScenarioConfig
    laws: list[LawResult]
    timing_ms: dict[str, dict[str, float]] = field(default_factory=dict)
    sckf_prior: dict[str, FloatArray] | None = None  # SC-KF bias-prior sensitivity


def _vision_noise(cfg: FusionScenarioConfig, path: FloatArray) -> VisionNoise:
    dist = np.linalg.norm(path - np.asarray(cfg.target), axis=1)
    return VisionNoise(
        cfg.sigma_v_min,
        cfg.sigma_v_max,
        np.asarray(cfg.vision_bias, dtype=float),
        float(dist.min()),
        float(dist.max()),
    )


def simulate_law(
    cfg: FusionScenarioConfig, law: TimeLaw, runs: int, seed: int
) -> tuple[Measurements, FloatArray]:
    """Measurements of ``runs`` runs of one time law and the true positions at the frames."""
    truth = circle_motion(law, cfg.duration_s, cfg.dt_imu, cfg.radius, cfg.tilt, cfg.euler)
    N = cfg.samples_per_frame
    vis = _vision_noise(cfg, truth.position)
    imu = ImuNoise(np.asarray(cfg.sigma_acc, dtype=float), np.asarray(cfg.sigma_euler, dtype=float))
    rng = np.random.default_rng([seed, TIME_LAWS.index(law)])
    meas = simulate_measurements(truth, N, imu, vis, cfg.target, runs, rng, dropout=cfg.dropout)
    return meas, truth.position[: meas.frames * N + 1 : N]


def run_methods(cfg: FusionScenarioConfig, meas: Measurements) -> dict[str, Estimate]:
    """Every method of the comparison on the same measurements."""
    bias = np.full(3, cfg.vision_bias)
    vis = vision_only(meas)
    debiased = Estimate(
        "vision_debiased",
        vis.positions - bias * np.arange(meas.frames + 1)[None, :, None],
        vis.step_seconds,
        vis.moment_seconds,
    )
    return {
        "vision": vis,
        "pareto": run_pareto(meas),
        "pareto_grid": run_pareto(meas, knee="grid", rho_step=cfg.rho_step),
        "sckf": run_sckf(meas, 0.0, cfg.sckf_bias_prior_std, cfg.sckf_velocity_std),
        "sckf_known": run_sckf(meas, bias, cfg.sckf_known_bias_std, cfg.sckf_velocity_std),
        "vision_debiased": debiased,
    }


def measure_step_times(
    cfg: FusionScenarioConfig, repeats: int = 3, batch: int = 1
) -> dict[str, float]:
    """Median thread CPU time per vision period (ms) of each method, IMU processing of the period
    included, plus the acceleration-error moments that both methods compute. With
    ``batch`` > 1 the filters run B runs at once and the time is per run (amortised)."""
    meas, _ = simulate_law(cfg, "trapezoidal", batch, cfg.seed + 1_000)
    variants: dict[str, Callable[[], Estimate]] = {
        "pareto": lambda: run_pareto(meas),
        "pareto_grid": lambda: run_pareto(meas, knee="grid", rho_step=cfg.rho_step),
        "pareto_grid_fine": lambda: run_pareto(meas, knee="grid", rho_step=cfg.rho_step / 10),
        "sckf": lambda: run_sckf(meas, 0.0, cfg.sckf_bias_prior_std, cfg.sckf_velocity_std),
        "sckf_per_sample": lambda: run_sckf(
            meas, 0.0, cfg.sckf_bias_prior_std, cfg.sckf_velocity_std, per_sample=True
        ),
    }
    out: dict[str, float] = {}
    moments: list[float] = []
    for name, fn in variants.items():
        fn()  # warm-up
        runs = [fn() for _ in range(repeats)]
        out[name] = float(np.median([np.median(r.step_seconds) for r in runs]) * 1e3 / batch)
        moments.extend(float(np.median(r.moment_seconds)) for r in runs)
    out["moments"] = float(np.median(moments) * 1e3 / batch)
    return out


def _knee_example(meas: Measurements, pareto: Estimate) -> tuple[float, float, float, float]:
    m = meas.frames // 2
    ex = pareto.extras
    return (
        float(meas.vision_var[0, m, 0]),
        float(meas.vision_bias[0]),
        float(ex["eta_a"][0, m, 0]),
        float(ex["gamma"][0, m, 0]),
    )


def run_scenario(
    cfg: FusionScenarioConfig,
    laws: tuple[TimeLaw, ...] = TIME_LAWS,
    advance: Callable[[str], None] | None = None,
    timing: bool = True,
    prior_sweep: bool = True,
) -> ScenarioResult:
    """Monte-Carlo comparison over the time laws; ``advance(description)`` is called
    after each law (progress bars)."""
    results = []
    for law in laws:
        meas, frames = simulate_law(cfg, law, cfg.runs, cfg.seed)
        est = run_methods(cfg, meas)
        norms = {k: error_norms(e, frames) for k, e in est.items()}
        results.append(
            LawResult(
                law=law,
                t_frames=np.arange(meas.frames + 1, dtype=np.float64) * cfg.dt_vision,
                truth_frames=frames,
                mean_error={k: v.mean(axis=1) for k, v in norms.items()},
                error_norm=norms,
                first_run_positions={k: e.positions[0] for k, e in est.items()},
                beta=est["pareto"].extras["beta"],
                sckf_bias=est["sckf"].extras["bias"],
                knee_agreement=float(
                    np.max(np.abs(est["pareto"].extras["beta"] - est["pareto_grid"].extras["beta"]))
                ),
                knee_example=_knee_example(meas, est["pareto"]),
            )
        )
        if advance is not None:
            advance(f"{cfg.mode} {law}")
    res = ScenarioResult(cfg, results)
    if prior_sweep:
        res.sckf_prior = sckf_prior_errors(cfg)
        if advance is not None:
            advance(f"{cfg.mode} SC-KF prior")
    if timing:
        res.timing_ms = {cfg.mode: measure_step_times(cfg)}
        if advance is not None:
            advance(f"{cfg.mode} timing")
    return res


def sckf_prior_errors(
    cfg: FusionScenarioConfig,
    stds_m: tuple[float, ...] = SCKF_PRIOR_STDS_M,
    law: TimeLaw = "cubic",
) -> dict[str, FloatArray]:
    """Sensitivity of the bias-estimating SC-KF to its bias prior std, next to Pareto and
    vision only on the same runs: the time-averaged error norm of every run (m) by label."""
    meas, frames = simulate_law(cfg, law, cfg.runs, cfg.seed)
    errors = {
        METHOD_LABELS["vision"]: error_norms(vision_only(meas), frames).mean(axis=1),
        METHOD_LABELS["pareto"]: error_norms(run_pareto(meas), frames).mean(axis=1),
    }
    for sd in stds_m:
        est = run_sckf(meas, 0.0, sd, cfg.sckf_velocity_std)
        errors[f"SC-KF, bias prior 0 ± {sd * 1e3:g} mm"] = error_norms(est, frames).mean(axis=1)
    return errors
