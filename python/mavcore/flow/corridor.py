"""Corridor scenario of thesis 2.3: a 25 m corridor whose free width changes between 2 m
and 1 m while its centre line shifts, flown with the closed-form velocity estimator, the
optical-flow depth map and the navigation controller in the loop.

World frame of (1.1): x along the corridor, y to the right, z down. The vehicle flies at
z = 0; walls are vertical, given as polylines ``y(x)`` of the left (y < centre) and right
wall.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, Optional

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from mavcore.config import ConfigModel
from mavcore.flow.camera_loop import CameraSensor, wide_camera
from mavcore.flow.control import NavigationConfig, NavigationController
from mavcore.flow.corridor_world import (
    CORRIDORS,
    Corridor,
    corridor_max_width,
    corridor_min_width,
)
from mavcore.flow.optical_flow import depth_map
from mavcore.flow.vehicle import PointMassQuadrotor
from mavcore.flow.velocity import (
    ImuWindowBuffer,
    VelocityEstimate,
    acceleration_moments,
    propagate_velocity,
    relative_displacement,
    solve_velocity,
    solve_velocity_robust,
    station_terms,
    tracked_station_bearings,
)

FloatArray = NDArray[np.float64]


class CorridorConfig(ConfigModel):
    """Scenario parameters (thesis 2.3 where given; noise levels are ours)."""

    env_area = "CORRIDOR"

    corridor: Literal["thesis", "narrow"] = "thesis"
    sensing: Literal["points", "camera"] = Field(
        "points",
        description="simulated feature points, or rendered images + LK (camera in the loop)",
    )
    camera_yaw_deg: float = Field(60.0, description="yaw of the two side cameras from the nose")
    camera_hfov_deg: float = Field(90.0, gt=0, lt=170, description="horizontal field of view")
    camera_width: int = Field(800, gt=0, description="image width (px); height is 5/8 of it")
    image_noise: float = Field(2.0, ge=0, description="std of the image noise (grey levels)")
    camera_bearing_sigma: float = Field(
        5e-4,
        gt=0,
        description="LK direction accuracy assumed by the estimator in camera mode (rad)",
    )
    camera_flow_prediction: Literal["none", "rotation", "full"] = Field(
        "rotation",
        description="LK start points: none, gyro rotation only, or rotation plus the "
        "translation predicted from the velocity and the last depth map",
    )
    camera_distance_quantile: Optional[float] = Field(
        0.1, gt=0, lt=1, description="navigation.distance_quantile used in camera mode"
    )
    camera_robust_features: Optional[int] = Field(
        8,
        ge=2,
        description="robust_features used in camera mode when robust_features is None: the "
        "n_f features with the most parallax are the ones LK loses at speed (tracks that "
        "converge short of the true motion and still pass the forward-backward check)",
    )
    seed: int = 0
    T: float = Field(0.01, gt=0, description="IMU period (s)")
    N: int = Field(10, ge=1, description="IMU samples per image")
    n_s: int = Field(2, ge=2, description="visual stations of the velocity estimator")
    n_f: int = Field(2, ge=1, description="features of the velocity estimator")
    feature_density: float = Field(15.0, gt=0, description="wall features per metre")
    max_range: float = Field(6.0, gt=0, description="farthest detectable feature (m)")
    bearing_noise_rad: float = Field(
        2e-4, ge=0, description="std of the feature direction noise (rad)"
    )
    acc_noise: float = Field(0.02, ge=0, description="accelerometer noise std per sample (m/s^2)")
    gyro_noise: float = Field(0.002, ge=0, description="gyro noise std per sample (rad/s)")
    start_offset: float = Field(-0.6, description="start y relative to the centre line (m)")
    vehicle_radius: float = Field(0.15, gt=0, description="collision radius (m)")
    max_time: float = Field(60.0, gt=0, description="give up after this long (s)")
    stop_on_collision: bool = Field(True, description="end the run when the vehicle hits a wall")
    robust_features: Optional[int] = Field(
        None, ge=2, description="RANSAC among this many tracked features (None: thesis, no RANSAC)"
    )
    velocity_filter: bool = Field(
        True,
        description="fuse closed-form estimates with the IMU prediction "
        "(False: use them raw, as the thesis)",
    )
    velocity_process_noise: float = Field(
        0.05, gt=0, description="std (m/s) per image of unmodelled IMU error in the fusion"
    )
    velocity_gate_chi2: float = Field(
        16.27, gt=0, description="Mahalanobis gate of the fusion (3 dof, 99.9%)"
    )
    navigation: NavigationConfig = Field(default_factory=NavigationConfig)

    @property
    def sensing_label(self) -> str:
        return "camera in the loop" if self.sensing == "camera" else "simulated features"


@dataclass
class CorridorRun:
    """Time series of one run: ``t``/``p``/``v`` at the IMU rate (true), the rest at the
    image rate."""

    config: CorridorConfig
    corridor: Corridor
    t: FloatArray
    p: FloatArray
    v: FloatArray
    frame_t: FloatArray
    frame_p: FloatArray
    v_true: FloatArray
    v_est: FloatArray
    status: list[str]
    e_lateral: FloatArray
    d_left: FloatArray
    d_right: FloatArray
    delta_psi: FloatArray
    psi_planned: FloatArray
    f_cruise: FloatArray
    f_lateral: FloatArray
    n_features: FloatArray
    completed: bool
    metrics: dict = field(default_factory=dict)


@dataclass
class FlowPredictor:
    """Where the features of the last image should appear now: with their last distance
    ``d`` (from the depth map) at ``R (d f) + r``, else rotated only (far away). ``R`` is
    ``R_{k-N}^k`` from the gyro and ``r`` the displacement (2.11) of the last image's frame
    seen from the current one. Cameras use it as the starting point of LK."""

    R_cur_prev: FloatArray
    r_prev_in_cur: FloatArray
    ids: NDArray[np.int64]
    distances: FloatArray

    def __call__(self, ids: NDArray, bearings_prev: FloatArray) -> FloatArray:
        d = np.full(len(ids), np.nan)
        if len(self.ids):
            pos = np.clip(np.searchsorted(self.ids, ids), 0, len(self.ids) - 1)
            hit = self.ids[pos] == ids
            d[hit] = self.distances[pos[hit]]
        rotated = np.atleast_2d(bearings_prev) @ self.R_cur_prev.T
        known = np.isfinite(d) & (d > 0)
        moved = (
            rotated * np.where(known, d, 1.0)[:, None]
            + np.where(known, 1.0, 0.0)[:, None] * self.r_prev_in_cur
        )
        return moved / np.linalg.norm(moved, axis=1, keepdims=True)


Sensor = Callable[
    [int, FloatArray, FloatArray, Optional[FlowPredictor]], tuple[NDArray[np.int64], FloatArray]
]


def _point_sensor(
    corridor: Corridor, cfg: CorridorConfig, rng: np.random.Generator
) -> tuple[Sensor, FloatArray]:
    """Simulated feature points (the thesis' sensing level): ids and noisy unit vectors
    in the body frame of the visible wall features."""
    points, _ = corridor.sample_wall_points(rng, cfg.feature_density)

    def sense(
        _frame: int, p: FloatArray, R_wb: FloatArray, _predict: FlowPredictor | None = None
    ) -> tuple[NDArray[np.int64], FloatArray]:
        ids = np.flatnonzero(corridor.visible(p, points, cfg.max_range))
        f = (points[ids] - p) @ R_wb
        f /= np.linalg.norm(f, axis=1, keepdims=True)
        if cfg.bearing_noise_rad > 0:
            f += rng.normal(0, cfg.bearing_noise_rad, f.shape)
            f /= np.linalg.norm(f, axis=1, keepdims=True)
        return ids, f

    return sense, points


def run_corridor(
    config: CorridorConfig | None = None,
    sensor: Sensor | None = None,
    progress: Callable[[float], None] | None = None,
) -> CorridorRun:
    """Fly the corridor; ``sensor(frame, p, R_world_body, predictor) -> (ids,
    bearings_body)`` overrides the simulated feature points (e.g. the camera in the loop)."""
    cfg = config or CorridorConfig()
    if cfg.sensing == "camera" and cfg.robust_features is None:
        cfg = cfg.model_copy(update={"robust_features": cfg.camera_robust_features})
    corridor = CORRIDORS[cfg.corridor]
    rng = np.random.default_rng(cfg.seed)
    if sensor is None and cfg.sensing == "camera":
        camera = wide_camera(cfg.camera_hfov_deg, cfg.camera_width, cfg.camera_width * 5 // 8)
        sensor = CameraSensor(
            corridor, rng, cfg.camera_yaw_deg, camera, image_noise=cfg.image_noise
        )
    elif sensor is None:
        sensor, _ = _point_sensor(corridor, cfg, rng)
    T, N, n_s = cfg.T, cfg.N, cfg.n_s
    dt = N * T
    y0 = float(corridor.centre_at(0.0)) + cfg.start_offset
    quad = PointMassQuadrotor(T, position=np.array([0.0, y0, 0.0]))
    nav = cfg.navigation
    if cfg.sensing == "camera" and cfg.camera_distance_quantile is not None:
        nav = nav.model_copy(update={"distance_quantile": cfg.camera_distance_quantile})
    ctrl = NavigationController(nav, dt)
    imu = ImuWindowBuffer(T, n_s * N)
    R_est = quad.attitude.copy()  # attitude from gyro integration, known at start
    v_est = np.zeros(3)  # the vehicle starts at rest: a known initial velocity
    P = np.zeros((3, 3))  # its covariance
    history: list[tuple[NDArray, FloatArray]] = []  # (ids, bearings) of the last n_s+1 frames
    last_depth: tuple[NDArray, FloatArray] = (np.zeros(0, np.int64), np.zeros(0))
    rec: dict[str, list] = {
        k: []
        for k in (
            "t",
            "p",
            "v",
            "frame_t",
            "frame_p",
            "v_true",
            "v_est",
            "status",
            "e",
            "dL",
            "dR",
            "dpsi",
            "psi",
            "fc",
            "fl",
            "nf",
        )
    }
    command = np.zeros(3)
    n_steps = int(round(cfg.max_time / T))
    completed = False
    frame = 0
    for step in range(n_steps + 1):
        t = step * T
        rec["t"].append(t)
        rec["p"].append(quad.position.copy())
        rec["v"].append(quad.velocity.copy())
        if quad.position[0] >= corridor.x[-1]:
            completed = True
            break
        if (
            cfg.stop_on_collision
            and corridor.clearance(quad.position[None, :2])[0] < cfg.vehicle_radius
        ):
            break  # crashed: the run ends incomplete, the metrics count the collision
        if step % N == 0:
            predict = None
            if len(imu) >= N:
                R_k_from, acc = imu.window(min(len(imu), n_s * N))
                # (2.9): carry the velocity over the image period with the IMU.
                v_est = propagate_velocity(v_est, R_k_from, acc, N, T)
                # (2.11) with the predicted velocity: where the last image's frame is.
                r_prev = relative_displacement(v_est, acceleration_moments(acc, R_k_from, N), N, T)
                if cfg.camera_flow_prediction == "full":
                    predict = FlowPredictor(R_k_from[N], r_prev, *last_depth)
                elif cfg.camera_flow_prediction == "rotation":
                    no_depth = (np.zeros(0, np.int64), np.zeros(0))
                    predict = FlowPredictor(R_k_from[N], r_prev, *no_depth)
            ids, f = sensor(frame, quad.position.copy(), quad.attitude, predict)
            history.append((ids, f))
            del history[: -(n_s + 1)]
            status = "init"
            if len(imu) >= N:
                Rn = R_k_from[N]
                P = Rn @ P @ Rn.T + (
                    N * T**2 * cfg.acc_noise**2 + cfg.velocity_process_noise**2
                ) * np.eye(3)
                if len(history) == n_s + 1:
                    est = _estimate(history, R_k_from, acc, cfg, rng)
                    status = est.status
                    if est.ok and not cfg.velocity_filter:
                        v_est = est.velocity
                    elif est.ok:
                        v_est, P, accepted = _fuse(v_est, P, est, cfg.velocity_gate_chi2)
                        status = "ok" if accepted else "gated"
                # Depth map from the flow between the last two images (2.1)-(2.4).
                ids_prev, f_prev = history[-2] if len(history) >= 2 else (ids[:0], f[:0])
                _, ia, ib = np.intersect1d(ids_prev, ids, return_indices=True)
                pts, dist = depth_map(v_est, f_prev[ia], f[ib], R_k_from[N], dt)
                pts_nav = pts @ R_est.T
                last_depth = (ids[ib], dist)
            else:
                pts_nav = np.zeros((0, 3))
            out = ctrl.update(pts_nav, R_est @ v_est)
            command = out.force
            rec["frame_t"].append(t)
            rec["frame_p"].append(quad.position.copy())
            rec["v_true"].append(quad.attitude.T @ quad.velocity)
            rec["v_est"].append(v_est.copy())
            rec["status"].append(status)
            for key, val in (
                ("e", out.e_lateral),
                ("dL", out.d_left),
                ("dR", out.d_right),
                ("dpsi", out.delta_psi),
                ("psi", out.psi_planned),
                ("fc", out.f_cruise),
                ("fl", out.f_lateral),
                ("nf", out.n_left + out.n_right),
            ):
                rec[key].append(val)
            frame += 1
            if progress is not None:
                progress(min(1.0, quad.position[0] / corridor.length))
        gyro, acc_s = quad.step(command)
        gyro_m = gyro + rng.normal(0, cfg.gyro_noise, 3) if cfg.gyro_noise > 0 else gyro
        acc_m = acc_s + rng.normal(0, cfg.acc_noise, 3) if cfg.acc_noise > 0 else acc_s
        imu.push(gyro_m, acc_m)
        R_est = R_est @ _rotvec_matrix(gyro_m * T)
    arr = {k: np.asarray(v) for k, v in rec.items() if k != "status"}
    run = CorridorRun(
        cfg,
        corridor,
        arr["t"],
        arr["p"],
        arr["v"],
        arr["frame_t"],
        arr["frame_p"],
        arr["v_true"],
        arr["v_est"],
        rec["status"],
        arr["e"],
        arr["dL"],
        arr["dR"],
        arr["dpsi"],
        arr["psi"],
        arr["fc"],
        arr["fl"],
        arr["nf"],
        completed,
    )
    run.metrics = corridor_metrics(run)
    return run


def _fuse(
    v_pred: FloatArray, P: FloatArray, est: VelocityEstimate, gate_chi2: float
) -> tuple[FloatArray, FloatArray, bool]:
    """Kalman update of the IMU-predicted velocity with a closed-form estimate and its
    covariance; estimates failing the Mahalanobis gate are rejected."""
    Rm = est.velocity_cov if np.all(np.isfinite(est.velocity_cov)) else np.eye(3)
    S = P + Rm
    innov = est.velocity - v_pred
    if float(innov @ np.linalg.solve(S, innov)) > gate_chi2:
        return v_pred, P, False
    K = P @ np.linalg.inv(S)
    return v_pred + K @ innov, (np.eye(3) - K) @ P, True


def _rotvec_matrix(rv: FloatArray) -> FloatArray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(rv).as_matrix()


def _estimate(
    history: list[tuple[NDArray, FloatArray]],
    R_k_from: FloatArray,
    acc: FloatArray,
    cfg: CorridorConfig,
    rng: np.random.Generator,
) -> VelocityEstimate:
    """Closed-form velocity from the ``n_f`` features with the most parallax tracked over
    all ``n_s + 1`` images, or RANSAC with ``n_f``-feature samples among the
    ``robust_features`` with the most parallax."""
    n_s, N = cfg.n_s, cfg.N
    R_s, a_bar, stations = station_terms(R_k_from, acc, N, n_s)
    robust = cfg.robust_features is not None
    picked = tracked_station_bearings(history, R_s, cfg.robust_features if robust else cfg.n_f)
    if picked is None:
        return VelocityEstimate(
            "degenerate",
            np.full(3, np.nan),
            np.full(cfg.n_f, np.nan),
            f"fewer than {cfg.n_f} features tracked over {n_s + 1} images",
        )
    fk, fs = picked
    sigma_bearing = cfg.camera_bearing_sigma if cfg.sensing == "camera" else cfg.bearing_noise_rad
    options: dict[str, Any] = dict(sigma_acc=cfg.acc_noise, sigma_bearing=sigma_bearing)
    if robust:
        return solve_velocity_robust(
            fk,
            fs,
            R_s,
            a_bar,
            stations,
            N,
            cfg.T,
            rng=rng,
            sample_size=cfg.n_f,
            inlier_angle=3 * sigma_bearing,
            **options,
        )
    return solve_velocity(fk, fs, R_s, a_bar, stations, N, cfg.T, **options)


def corridor_metrics(run: CorridorRun) -> dict:
    """Clearance, collisions, speed in narrow / wide parts, completion time, velocity error."""
    corridor = run.corridor
    xy = run.p[:, :2]
    clearance = corridor.clearance(xy)
    speed = np.linalg.norm(run.v[:, :2], axis=1)
    width = np.asarray(corridor.width_at(xy[:, 0]))
    narrow = width <= corridor_min_width(corridor) + 0.05
    wide = width >= corridor_max_width(corridor) - 0.05
    touching = clearance < run.config.vehicle_radius
    collisions = int(np.sum(np.diff(touching.astype(int)) == 1) + int(touching[0]))
    ok = np.array([s == "ok" for s in run.status])
    err = np.linalg.norm(run.v_est - run.v_true, axis=1)
    return {
        "completed": bool(run.completed),
        "completion_time_s": float(run.t[-1]) if run.completed else None,
        "min_clearance_m": float(clearance.min()),
        "collisions": collisions,
        "mean_speed_narrow_mps": float(speed[narrow].mean()) if narrow.any() else None,
        "mean_speed_wide_mps": float(speed[wide].mean()) if wide.any() else None,
        "mean_speed_mps": float(speed.mean()),
        "velocity_rmse_mps": float(np.sqrt(np.mean(err**2))),
        "estimates_used_fraction": float(ok.mean()) if len(ok) else 0.0,
    }
