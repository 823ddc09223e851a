"""The velocity estimator and its IMU terms on real MAV data (EuRoC V1_01_easy).

Two checks, both honest about what real data allows:

- :func:`rest_velocity`: on the 95 real cam0 frames the vehicle sits still, so the
  closed form (2.15) must report the window unobservable (or degenerate: no parallax),
  or give a velocity near zero, never a large wrong one.
- :func:`imu_integration_error`: on the moving part of the real 200 Hz IMU, the
  displacement predicted by (2.11)-(2.12) from the ground-truth velocity and the
  gravity- and bias-compensated IMU samples, against the ground-truth displacement.

EuRoC conventions: world z up, ``g_world = (0, 0, -9.81)``; the IMU frame is the body
frame; the accelerometer measures the specific force ``R^T (a_world - g_world)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mavcore.errors import DataFormatError
from mavcore.flow.optical_flow import FlowConfig, pixels_to_bearings, track_lk
from mavcore.flow.velocity import (
    VelocityEstimate,
    acceleration_moments,
    integrate_gyro,
    relative_displacement,
    solve_velocity,
    station_terms,
    tracked_station_bearings,
)
from mavcore.geometry import Z_UP
from mavcore.io.euroc import EurocSequence, ImuStream
from mavcore.io.textfiles import read_numeric_table

FloatArray = NDArray[np.float64]
G_WORLD = Z_UP.gravity


def read_vicon2gt_biases(path: str | Path) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(t (s), gyro bias (n, 3), accelerometer bias (n, 3)) from an ASL ground-truth csv
    with 17 columns (t, p, q_wxyz, v, b_w, b_a)."""
    table, _ = read_numeric_table(path, 17, delimiter=",")
    return table[:, 0] * 1e-9, table[:, 11:14], table[:, 14:17]


@dataclass
class ImuWindows:
    """Gravity-free, bias-compensated IMU in the thesis' form at image time ``t_k``."""

    T: float
    gyro: FloatArray  # (n, 3), newest first: omega_{k-j}, j = 1..n
    acc: FloatArray  # (n, 3), newest first: a_{k-j} (gravity removed), body frame k-j
    R_k_from: FloatArray  # (n + 1, 3, 3): R_{k-j}^k from the gyro


def imu_window(
    seq: EurocSequence, t_k: float, n: int, R_world_k: FloatArray, b_g: FloatArray, b_a: FloatArray
) -> ImuWindows:
    """The ``n`` IMU samples before ``t_k`` (which must be an IMU timestamp to 0.5 ms)."""
    imu = seq.imu
    if imu is None:
        raise DataFormatError(seq.path, "sequence has no imu0")
    k = int(np.clip(np.searchsorted(imu.timestamps, t_k), 1, len(imu.timestamps) - 1))
    k = k if abs(imu.timestamps[k] - t_k) <= abs(imu.timestamps[k - 1] - t_k) else k - 1
    if abs(imu.timestamps[k] - t_k) > 5e-4 or k < n:
        raise ValueError(f"no IMU sample at t={t_k:.4f} s with {n} samples before it")
    T = float(np.median(np.diff(imu.timestamps[k - n : k + 1])))
    j = np.arange(1, n + 1)
    gyro = imu.gyro[k - j] - b_g
    R_k_from = integrate_gyro(gyro, T)
    # (1.1) specific force -> gravity-free acceleration in each sample's body frame.
    R_world_from = np.einsum("ab,jbc->jac", R_world_k, R_k_from[1:])
    acc = imu.acc[k - j] - b_a + np.einsum("jba,b->ja", R_world_from, G_WORLD)
    return ImuWindows(T, gyro, acc, R_k_from)


def imu_integration_error(
    seq: EurocSequence,
    n: int,
    t_start: float = 5.0,
    t_end: float | None = None,
    use_biases: bool = True,
) -> dict:
    """(2.11)-(2.12) against the ground truth over windows of ``n`` IMU samples ending at
    each ground-truth time in ``[t_start, t_end]`` seconds after the first ground-truth
    sample; the ground-truth velocity enters (2.11), so the error is that of the IMU
    terms: the acceleration moment (2.12) and the gyro-integrated rotations."""
    gt = seq.groundtruth
    if gt is None or seq.groundtruth_velocity is None or seq.groundtruth_source is None:
        raise DataFormatError(seq.path, "needs the ASL ground truth with velocities")
    imu = _imu(seq)
    _, b_g_all, b_a_all = read_vicon2gt_biases(seq.groundtruth_source)
    t_rel = gt.timestamps - gt.timestamps[0]
    T_nominal = float(np.median(np.diff(imu.timestamps)))
    sel = (t_rel >= t_start) & (t_rel <= (np.inf if t_end is None else t_end))
    sel &= gt.timestamps - n * T_nominal >= max(gt.timestamps[0], imu.timestamps[0])
    sel &= gt.timestamps <= imu.timestamps[-1]
    idx = np.flatnonzero(sel)
    # One interpolation for all window starts (building the slerp is the costly part).
    T_ws_all = gt.interpolate(gt.timestamps[idx] - n * T_nominal)
    errors, disp, acc_term, rot_err = [], [], [], []
    for i, T_ws in zip(idx, T_ws_all):
        R_wk = gt.poses[i, :3, :3]
        b_g = b_g_all[i] if use_biases else np.zeros(3)
        b_a = b_a_all[i] if use_biases else np.zeros(3)
        w = imu_window(seq, gt.timestamps[i], n, R_wk, b_g, b_a)
        v_k = R_wk.T @ seq.groundtruth_velocity[i]
        a_bar = acceleration_moments(w.acc, w.R_k_from, n)
        r_pred = relative_displacement(v_k, a_bar, n, w.T)
        r_true = R_wk.T @ (T_ws[:3, 3] - gt.poses[i, :3, 3])
        errors.append(r_pred - r_true)
        disp.append(np.linalg.norm(r_true))
        acc_term.append(0.5 * w.T**2 * np.linalg.norm(a_bar))
        cos = (np.trace(w.R_k_from[n].T @ (R_wk.T @ T_ws[:3, :3])) - 1) / 2
        rot_err.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    e = np.linalg.norm(np.array(errors), axis=1)
    return {
        "n_samples": n,
        "windows": int(len(e)),
        "biases": "vicon2gt" if use_biases else "none",
        "rmse_mm": float(1e3 * np.sqrt(np.mean(e**2))),
        "median_mm": float(1e3 * np.median(e)),
        "mean_displacement_mm": float(1e3 * np.mean(disp)),
        "mean_acc_term_mm": float(1e3 * np.mean(acc_term)),
        "gyro_rotation_error_deg": float(np.mean(rot_err)),
    }


def track_frames(
    seq: EurocSequence, config: FlowConfig | None = None
) -> list[tuple[NDArray, FloatArray]]:
    """LK tracks through all cam0 frames: per frame (track ids, unit vectors in the body
    frame), with new Shi-Tomasi corners when fewer than half remain."""
    cfg = config or FlowConfig(max_corners=200)
    cam = seq.cam0
    R_bc = cam.T_body_cam[:3, :3]
    out = []
    prev = None
    pts = np.zeros((0, 2), np.float32)
    ids = np.zeros(0, np.int64)
    next_id = 0
    for i in range(len(cam)):
        img = cam.load(i)
        if prev is not None and len(pts):
            tr = track_lk(prev, img, pts, cfg)
            pts, ids = tr.pts1, ids[tr.index]
        if len(pts) < cfg.max_corners // 2:
            from mavcore.flow.optical_flow import detect_shi_tomasi

            new = detect_shi_tomasi(img, cfg)
            far = [
                np.min(np.linalg.norm(pts - q, axis=1)) > cfg.min_distance if len(pts) else True
                for q in new
            ]
            new = new[np.array(far, bool)] if len(new) else new
            pts = np.vstack([pts, new]).astype(np.float32)
            ids = np.concatenate([ids, next_id + np.arange(len(new))])
            next_id += len(new)
        f = pixels_to_bearings(cam.camera, pts) @ R_bc.T
        order = np.argsort(ids)
        out.append((ids[order], f[order]))
        prev = img
    return out


def _imu(seq: EurocSequence) -> ImuStream:
    if seq.imu is None:
        raise DataFormatError(seq.path, "needs the IMU (mav0/imu0)")
    return seq.imu


def datasheet_accelerometer_noise(seq: EurocSequence) -> float:
    """Per-sample accelerometer standard deviation from the datasheet white-noise density
    of ``imu0/sensor.yaml`` at the IMU rate (no rotor vibration)."""
    imu = _imu(seq)
    rate = 1.0 / float(np.median(np.diff(imu.timestamps)))
    return float(imu.noise.get("accelerometer_noise_density", 0.0) * np.sqrt(rate))


def static_accelerometer_noise(seq: EurocSequence, duration: float = 1.0) -> float:
    """Per-sample accelerometer standard deviation (mean over the axes) during the first
    ``duration`` seconds, when the vehicle stands still: a static noise calibration that
    includes the rotor vibration the datasheet density leaves out."""
    imu = _imu(seq)
    m = imu.timestamps < imu.timestamps[0] + duration
    return float(np.mean(imu.acc[m].std(axis=0)))


# Constant acceleration error left by gravity and bias compensation on this data: the
# ground-truth attitude error (~0.2 deg, i.e. 9.81 sin 0.2 deg = 0.034 m/s^2) dominates the
# accelerometer bias drift (random walk 3e-3 m/s^3/sqrt(Hz)) over a 0.1 s window.
EUROC_ACC_BIAS_SIGMA = 0.034


def rest_velocity(
    seq: EurocSequence,
    n_s: int = 2,
    n_f: int | None = 2,
    sigma_bearing: float = 0.0,
    sigma_acc_bias: float = EUROC_ACC_BIAS_SIGMA,
    tracks: list | None = None,
    sigma_acc: float | None = None,
) -> list[VelocityEstimate]:
    """Closed-form velocity at every cam0 frame with ``n_s`` stations (N = 10 IMU samples
    per image at 20 Hz / 200 Hz) from the tracked features: the ``n_f`` with the largest
    rotation-compensated parallax, or all of them when ``n_f`` is None. ``tracks`` (from
    :func:`track_frames`) avoids tracking again. ``sigma_acc`` is the per-sample
    accelerometer noise; default: :func:`static_accelerometer_noise`, the spread measured
    over the first second at rest with the rotors spinning (0.5 m/s^2 on V1_01), because
    the datasheet density of ``imu0/sensor.yaml`` (0.03 m/s^2 per sample) leaves out the
    rotor vibration and makes the solver accept windows whose acceleration term is only
    vibration (17 of 93 at rest, up to 5.4 cm/s). Pass the datasheet value to compare."""
    gt = seq.groundtruth
    if gt is None or seq.groundtruth_source is None:
        raise DataFormatError(seq.path, "needs the ASL ground truth (attitude for gravity)")
    _, b_g_all, b_a_all = read_vicon2gt_biases(seq.groundtruth_source)
    imu_dt = np.median(np.diff(_imu(seq).timestamps))
    N = int(round(np.median(np.diff(seq.cam0.timestamps)) / imu_dt))
    if sigma_acc is None:
        sigma_acc = static_accelerometer_noise(seq)
    tracks = tracks if tracks is not None else track_frames(seq)
    results = []
    for k in range(n_s, len(tracks)):
        t_k = seq.cam0.timestamps[k]
        i = int(np.argmin(np.abs(gt.timestamps - t_k)))
        w = imu_window(seq, t_k, n_s * N, gt.poses[i, :3, :3], b_g_all[i], b_a_all[i])
        R_s, a_bar, stations = station_terms(w.R_k_from, w.acc, N, n_s)
        picked = tracked_station_bearings(tracks[k - n_s : k + 1], R_s, n_f)
        if picked is None:
            results.append(
                VelocityEstimate(
                    "degenerate",
                    np.full(3, np.nan),
                    np.zeros(0),
                    f"too few features tracked over {n_s + 1} frames",
                )
            )
            continue
        fk, fs = picked
        results.append(
            solve_velocity(
                fk,
                fs,
                R_s,
                a_bar,
                stations,
                N,
                w.T,
                sigma_acc=sigma_acc,
                sigma_bearing=sigma_bearing,
                sigma_acc_bias=sigma_acc_bias,
            )
        )
    return results
