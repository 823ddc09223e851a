"""The scenarios of thesis 2.9-2.10: swoop (Figs 2.16-2.18), hover with an initial image
error, hovering above a moving cylinder, and a delay/noise robustness sweep."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Literal, Optional

import numpy as np
from pydantic import Field

from mavcore.config import ConfigModel
from mavcore.servo.control import ServoGains, StabilityReport, stability_conditions
from mavcore.servo.dynamics import PlanarQuadrotor
from mavcore.servo.flatness import flat_to_inputs
from mavcore.servo.geometry import CylinderGeometry
from mavcore.servo.minsnap import PiecewisePolynomial, min_snap
from mavcore.servo.planning import PlanLimits, plan_image_trajectory
from mavcore.servo.simulation import SimulationConfig, SimulationResult, filter_for_noise, simulate

ScenarioName = Literal["swoop", "hover", "moving-target"]


class ServoScenarioConfig(ConfigModel):
    """Everything a servo scenario run depends on (written next to its results)."""

    env_area = "SERVO"

    radius: float = Field(0.05, gt=0, description="cylinder radius R_t [m]")
    max_range: float = Field(3.0, gt=0, description="workspace bound B_r [m]")
    mass: float = Field(0.5, gt=0)
    inertia: float = Field(2.5e-3, gt=0)
    k_p: float = 8.0
    k_d: float = 3.6
    k_r: float = 2.25
    k_omega: float = 0.135
    vision_rate: float = Field(65.0, gt=0, description="Hz (thesis 2.8)")
    attitude_rate: float = Field(1000.0, gt=0, description="Hz (thesis 2.8)")
    delay: float = Field(0.0, ge=0, description="measurement delay [s]")
    noise: float = Field(0.0, ge=0, description="std of measured calibrated edge coordinates")
    initial_error: float = Field(
        0.1, description="initial error in each image coordinate (Fig 2.16)"
    )
    tracker: bool = Field(False, description="render images and run the ViSP tracker in the loop")
    image_noise: float = Field(2.0, ge=0, description="grey-level noise of rendered images")
    tracker_noise_px: float = Field(
        0.3, ge=0, description="edge noise the filter assumes with the tracker [px]"
    )
    background: str = "hubble_deep_field"
    # swoop: 0.5 m of x and 1 m of z (Figs 2.17-2.18)
    start: tuple[float, float] = (-0.25, 1.6)
    pickup: tuple[float, float] = (0.0, 0.6)
    finish: tuple[float, float] = (0.25, 1.6)
    segment_time: float = Field(
        2.0, gt=0, description="s from start to pickup and pickup to finish"
    )
    hold: float = Field(1.0, ge=0, description="s of hover after the trajectory")
    max_pitch_deg: Optional[float] = Field(None, gt=0, description="planner attitude limit")
    half_fov_deg: Optional[float] = Field(None, gt=0, description="planner visibility limit")
    # hover and moving target
    hover: tuple[float, float] = (0.0, 1.0)
    hover_time: float = Field(5.0, gt=0)
    target_amplitude: float = Field(0.2, ge=0, description="m, moving target along x")
    target_frequency: float = Field(0.2, ge=0, description="Hz")
    converge_tol: float = Field(0.01, gt=0, description="final image error counted as converged")
    seed: int = 0

    def geometry(self) -> CylinderGeometry:
        return CylinderGeometry(self.radius, self.max_range, 1.0)

    def vehicle(self) -> PlanarQuadrotor:
        return PlanarQuadrotor(self.mass, self.inertia)

    def gains(self) -> ServoGains:
        return ServoGains(self.k_p, self.k_d, self.k_r, self.k_omega)

    def simulation(self, fx: float = 300.0) -> SimulationConfig:
        cfg = SimulationConfig(
            vision_rate=self.vision_rate,
            attitude_rate=self.attitude_rate,
            delay=self.delay,
            noise=self.noise,
            seed=self.seed,
        )
        # With the tracker the added noise (if any) comes on top of its own edge noise.
        assumed = (
            float(np.hypot(self.tracker_noise_px / fx, self.noise)) if self.tracker else self.noise
        )
        return (
            filter_for_noise(cfg.model_copy(update={"noise": assumed})).model_copy(
                update={"noise": self.noise}
            )
            if assumed > 0
            else cfg
        )


@dataclass
class ScenarioOutcome:
    name: str
    result: SimulationResult
    trajectory: PiecewisePolynomial
    metrics: dict
    stability: StabilityReport
    tracker_log: list | None
    target: Callable[[float], tuple[np.ndarray, np.ndarray]]


def build_trajectory(name: ScenarioName, cfg: ServoScenarioConfig) -> PiecewisePolynomial:
    geom, veh = cfg.geometry(), cfg.vehicle()
    if name == "swoop":
        limits = None
        if cfg.max_pitch_deg is not None or cfg.half_fov_deg is not None:
            limits = PlanLimits(
                max_pitch=None if cfg.max_pitch_deg is None else np.radians(cfg.max_pitch_deg),
                half_fov=None if cfg.half_fov_deg is None else np.radians(cfg.half_fov_deg),
            )
        T = cfg.segment_time
        return plan_image_trajectory(
            geom, veh, [cfg.start, cfg.pickup, cfg.finish], [0.0, T, 2 * T], limits
        )
    v = geom.gamma(np.array(cfg.hover))
    return min_snap(np.array([v, v]), [0.0, cfg.hover_time])


def target_motion(
    name: ScenarioName, cfg: ServoScenarioConfig
) -> Callable[[float], tuple[np.ndarray, np.ndarray]]:
    w = 2 * np.pi * cfg.target_frequency
    a = cfg.target_amplitude if name == "moving-target" else 0.0

    def motion(t: float) -> tuple[np.ndarray, np.ndarray]:
        return np.array([a * np.sin(w * t), 0.0]), np.array([a * w * np.cos(w * t), 0.0])

    return motion


def run_scenario(
    name: ScenarioName, cfg: ServoScenarioConfig, progress: Callable[[float], None] | None = None
) -> ScenarioOutcome:
    """Plan, fly and score one scenario."""
    geom, veh, gains = cfg.geometry(), cfg.vehicle(), cfg.gains()
    traj = build_trajectory(name, cfg)
    duration = traj.duration + (cfg.hold if name == "swoop" else 0.0)
    measure = None
    log: list | None = None
    if cfg.tracker:
        from mavcore.servo.camera_sim import CylinderCamera, tracker_measure

        cam = CylinderCamera(
            geom, background_texture=cfg.background, noise_levels=cfg.image_noise, seed=cfg.seed
        )
        log = []
        measure = tracker_measure(cam, log=log, keep_every=40)
    motion = target_motion(name, cfg)
    res = simulate(
        geom,
        veh,
        gains,
        traj,
        cfg.simulation(),
        initial_image_error=cfg.initial_error,
        duration=duration,
        measure=measure,
        target=motion,
        progress=progress,
    )
    d = traj.derivatives(np.linspace(traj.times[0], traj.times[-1], 400))
    # (2.47)-(2.48), (A.13) need the initial attitude errors: the vehicle starts level and at
    # rest while the first IBVS command asks for θ_c(0) and the plan for θ̇_d(0).
    att0, rate0 = 0.0, 0.0
    if len(res.t):
        att0 = float(res.theta[0] - res.theta_c[0])
        rate0 = -float(flat_to_inputs(geom, veh, d[:1]).theta_dot[0])
    stab = stability_conditions(
        geom,
        veh,
        gains,
        d,
        e_v0=np.full(2, cfg.initial_error),
        attitude_error0=att0,
        rate_error0=rate0,
    )
    metrics = res.metrics(skip=1.5) if len(res.t) else {}
    if len(res.t):
        metrics["image_rmse_all"] = res.metrics()["image_rmse"]
        metrics["peak_pitch_deg"] = res.metrics()["peak_pitch_deg"]
    if len(res.t):
        last = res.t >= res.t[-1] - 0.5
        metrics["final_image_error"] = float(
            np.mean(np.linalg.norm(res.v[last] - res.v_d[last], axis=1))
        )
    completed = bool(res.converged and res.t[-1] >= traj.times[0] + duration - 0.05)
    if name == "moving-target":
        # A PD law lags a moving target (no model of its motion): bounded tracking, not zero error.
        half = res.t >= res.t[0] + 0.5 * duration
        worst = (
            float(np.max(np.linalg.norm(res.v[half] - res.v_d[half], axis=1)))
            if len(res.t)
            else np.inf
        )
        metrics["max_image_error_2nd_half"] = worst
        metrics["converged"] = bool(completed and worst < 5 * cfg.converge_tol)
    else:
        # Flew to the end inside S with the features in view and ended within the tolerance.
        metrics["converged"] = bool(
            completed and metrics.get("final_image_error", np.inf) < cfg.converge_tol
        )
    if log:
        ok = [entry for entry in log if entry[2] is not None]
        err = np.array([np.abs(e[2] - e[1]) for e in ok]) if ok else np.zeros((0, 2))
        metrics["tracker_frames"] = len(log)
        metrics["tracker_lost"] = len(log) - len(ok)
        metrics["tracker_edge_rmse_px"] = (
            float(np.sqrt(np.mean(err**2))) if len(err) else float("nan")
        )
        metrics["tracker_edge_max_px"] = float(err.max()) if len(err) else float("nan")
        metrics["tracker_ms"] = float(1e3 * np.mean([entry[3] for entry in log]))
    return ScenarioOutcome(name, res, traj, metrics, stab, log, motion)


def robustness_sweep(
    cfg: ServoScenarioConfig,
    delays: list[float],
    noises: list[float],
    name: ScenarioName = "swoop",
    progress: Callable[[], None] | None = None,
) -> list[dict]:
    """Converged or not, and image RMSE, for each (delay, noise) with the geometric measurement."""
    rows = []
    for delay in delays:
        for noise in noises:
            c = cfg.model_copy(update={"delay": delay, "noise": noise, "tracker": False})
            o = run_scenario(name, c)
            m = o.metrics
            rows.append(
                {
                    "delay_ms": 1e3 * delay,
                    "noise": noise,
                    "converged": m["converged"],
                    "image_rmse": m.get("image_rmse", float("nan"))
                    if o.result.converged
                    else float("nan"),
                    "z_rmse": m.get("z_rmse", float("nan")) if o.result.converged else float("nan"),
                    "failure": o.result.failed,
                }
            )
            if progress:
                progress()
    return rows


__all__ = [
    "ServoScenarioConfig",
    "ScenarioOutcome",
    "run_scenario",
    "robustness_sweep",
    "build_trajectory",
]
