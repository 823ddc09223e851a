"""Both estimators on a real IMU: EuRoC MAV V1_01_easy (200 Hz, 145 s).

What is real and what is simulated:

- real: the body-frame accelerometer of the ADIS16448 and the motion (the official
  ground truth, TUM format, body frame);
- attitude: the ground-truth orientation plus the thesis' Euler-angle noise (4.2), standing
  in for an on-board attitude filter;
- vision: displacements between 20 Hz frames made from the ground truth with the thesis'
  noise model (4.4.1): bias E{w_V}, variance linear in the distance to a target point;
  optional dropouts.

The official orientation is known to be off (OpenVINS re-estimated it with vicon2gt): it
differs from the vicon2gt orientation by a constant body-side rotation of about 5.5 deg,
which would leak ~0.9 m/s^2 of gravity into the world acceleration. When the vicon2gt
file is present, that constant offset is estimated over the common time span and
applied to the official orientation (positions stay the official ones).

The accelerometer bias is estimated on the ground (the vehicle rests for the first seconds)
and subtracted, as the thesis assumes (4.2.1). The accelerometer's white-noise std, which
both estimators need, is measured from the data: the residual between the bias-corrected
readings and the specific force of the ground truth (positions differentiated twice with
a Savitzky-Golay filter) during the flight. That residual also holds vibration and
ground-truth errors, so it is the honest noise level these estimators face.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from pydantic import Field
from scipy.signal import savgol_filter
from scipy.spatial.transform import Rotation

from mavcore.config import ConfigModel
from mavcore.errors import DataFormatError
from mavcore.fusion.models import ImuNoise, Measurements, VisionNoise
from mavcore.fusion.moments import GRAVITY
from mavcore.fusion.runner import Estimate, error_norms, run_pareto, run_sckf, vision_only
from mavcore.fusion.scenario import METHOD_LABELS
from mavcore.io.euroc import EurocSequence
from mavcore.io.trajectory import Trajectory, read_tum_trajectory
from mavcore.report import TableData, pyplot

FloatArray = NDArray[np.float64]

GROUNDTRUTH_FILE = Path("groundtruth") / "V1_01_easy_official_gt_tum.txt"
VICON2GT_FILE = Path("groundtruth") / "V1_01_easy_vicon2gt_tum.txt"


class RealImuConfig(ConfigModel):
    """The real-IMU experiment (defaults: 20 Hz vision with the thesis' synchronous noise)."""

    samples_per_frame: int = Field(
        10, ge=1, description="IMU samples per vision frame (200 Hz / 10 = 20 Hz)"
    )
    sigma_euler: tuple[float, float, float] = Field(
        (0.02, 0.03, 0.01), description="attitude noise std (rad)"
    )
    sigma_v_min: float = Field(
        1e-3, ge=0, description="visual noise std at the nearest distance (m)"
    )
    sigma_v_max: float = Field(
        4e-3, ge=0, description="visual noise std at the farthest distance (m)"
    )
    vision_bias: float = Field(3e-4, description="visual displacement bias, every axis (m)")
    target: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="observed point (world, m)"
    )
    dropout: float = Field(
        0.0, ge=0, lt=1, description="probability of a missing visual displacement"
    )
    runs: int = Field(
        20, ge=1, description="Monte-Carlo draws of the simulated attitude and vision noise"
    )
    seed: int = Field(0, ge=0)
    rest_speed: float = Field(
        0.02, gt=0, description="speed below which the vehicle counts as at rest (m/s)"
    )
    sckf_bias_prior_std: float = Field(3e-4, gt=0, description="bias prior std when estimated (m)")
    sckf_known_bias_std: float = Field(1e-5, gt=0)


@dataclass
class RealImuData:
    """Real IMU samples on the ground-truth time base (K samples, M = K / N frames)."""

    t: FloatArray  # (K,)
    acc_body: FloatArray  # (K, 3) bias-corrected accelerometer
    euler_true: FloatArray  # (K, 3) ground-truth attitude (roll, pitch, yaw)
    positions: FloatArray  # (K + 1, 3) ground-truth positions (one extra for the last frame)
    acc_bias: FloatArray  # (3,) estimated on the ground
    orientation_offset_deg: float  # correction applied to the official orientation
    sigma_acc: FloatArray  # (3,) measured white-noise std of the accelerometer
    rest_seconds: float


def _orientation_offset(gt: Trajectory, vicon2gt: Path) -> FloatArray:
    """Constant body-side rotation R_off with R_vicon2gt = R_official R_off (identity when
    the vicon2gt file is absent)."""
    if not vicon2gt.is_file():
        return np.eye(3)
    ref = read_tum_trajectory(vicon2gt)
    common = (ref.timestamps >= gt.timestamps[0]) & (ref.timestamps <= gt.timestamps[-1])
    if common.sum() < 10:
        return np.eye(3)
    R_official = gt.interpolate(ref.timestamps[common])[:, :3, :3]
    R_ref = ref.poses[common, :3, :3]
    return Rotation.from_matrix(np.swapaxes(R_official, -1, -2) @ R_ref).mean().as_matrix()


def load_real_imu(
    sequence: str | Path, samples_per_frame: int = 10, rest_speed: float = 0.02
) -> RealImuData:
    """Read the EuRoC IMU and ground truth, estimate the accelerometer bias at rest and the
    noise std in flight. Raises DataFormatError when the files are missing or too short."""
    root = Path(sequence)
    gt_path = root / GROUNDTRUTH_FILE
    if not gt_path.is_file():
        raise DataFormatError(gt_path, "official ground truth (TUM format) not found")
    seq = EurocSequence(root)
    if seq.imu is None:
        raise DataFormatError(root, "no mav0/imu0 in the sequence")
    gt = read_tum_trajectory(gt_path)
    imu_t = seq.imu.timestamps
    inside = (imu_t >= gt.timestamps[0]) & (imu_t <= gt.timestamps[-1])
    t_all = imu_t[inside]
    # specific force in the body frame (identity T_BS for EuRoC; rotation only: the IMU is
    # the body origin of the ground truth)
    acc_all = seq.imu.acc[inside] @ seq.imu.T_body_imu[:3, :3].T
    N = int(samples_per_frame)
    K = ((len(t_all) - 1) // N) * N
    if K < 2 * N:
        raise DataFormatError(gt_path, f"only {len(t_all)} IMU samples inside the ground truth")
    poses = gt.interpolate(t_all[: K + 1])
    pos = poses[:, :3, 3]
    R_off = _orientation_offset(gt, root / VICON2GT_FILE)
    R = poses[:, :3, :3] @ R_off
    dt = float(np.median(np.diff(t_all)))
    # ground-truth velocity and acceleration: Savitzky-Golay over 0.2 s (41 samples)
    vel = savgol_filter(pos, 41, 3, deriv=1, delta=dt, axis=0)
    acc_world = savgol_filter(pos, 41, 3, deriv=2, delta=dt, axis=0)
    speed = np.linalg.norm(vel, axis=1)
    edge = 20  # half the filter window: derivatives at the very start are unreliable
    moving = np.flatnonzero(speed[edge:] > rest_speed)
    rest_end = edge + (int(moving[0]) if moving.size else len(speed) - edge)
    if rest_end - edge < 100:
        raise DataFormatError(
            gt_path,
            f"the vehicle rests only {(rest_end - edge) * dt:.2f} s: "
            "cannot estimate the accelerometer bias",
        )
    f_true = np.einsum("kji,kj->ki", R, acc_world + GRAVITY)  # specific force R^T (a + g)
    acc = acc_all[: K + 1]
    bias = np.mean(acc[edge:rest_end] - f_true[edge:rest_end], axis=0)
    corrected = acc - bias
    resid = corrected[rest_end:] - f_true[rest_end:]
    sigma = resid.std(axis=0)
    euler = Rotation.from_matrix(R).as_euler("ZYX")[:, ::-1]  # (roll, pitch, yaw)
    return RealImuData(
        t=t_all[:K],
        acc_body=corrected[:K],
        euler_true=np.unwrap(euler[:K], axis=0),
        positions=pos,
        acc_bias=bias,
        orientation_offset_deg=float(np.degrees(Rotation.from_matrix(R_off).magnitude())),
        sigma_acc=sigma,
        rest_seconds=(rest_end - edge) * dt,
    )


def real_imu_measurements(data: RealImuData, cfg: RealImuConfig) -> tuple[Measurements, FloatArray]:
    """Measurements of ``cfg.runs`` draws of attitude and vision noise over the real IMU,
    and the true positions at the vision frames."""
    N = cfg.samples_per_frame
    K = len(data.t)
    M = K // N
    rng = np.random.default_rng(cfg.seed)
    B = cfg.runs
    sig_e = np.asarray(cfg.sigma_euler)
    euler = data.euler_true[None] + rng.standard_normal((B, K, 3)) * sig_e  # (4.2)
    frames = data.positions[: M * N + 1 : N]
    dist = np.linalg.norm(frames[1:] - np.asarray(cfg.target), axis=1)
    vis_noise = VisionNoise(
        cfg.sigma_v_min,
        cfg.sigma_v_max,
        np.asarray(cfg.vision_bias, dtype=float),
        float(dist.min()),
        float(dist.max()),
    )
    var = np.broadcast_to(vis_noise.variance(dist)[None, :, None], (B, M, 3)).copy()
    vis = np.diff(frames, axis=0) + vis_noise.bias + rng.standard_normal((B, M, 3)) * np.sqrt(var)
    if cfg.dropout > 0:
        missing = rng.random((B, M)) < cfg.dropout
        missing[:, 0] = False
        vis[missing] = np.nan
    meas = Measurements(
        dt_imu=float(np.median(np.diff(data.t))),
        samples_per_frame=N,
        acc_body=np.broadcast_to(data.acc_body, (B, K, 3)),
        euler=euler,
        imu_noise=ImuNoise(data.sigma_acc, sig_e),
        vision=vis,
        vision_var=var,
        vision_bias=vis_noise.bias,
    )
    return meas, frames


@dataclass
class RealImuResult:
    config: RealImuConfig
    data: RealImuData
    t_frames: FloatArray
    truth_frames: FloatArray
    error_norm: dict[str, FloatArray]  # method -> (runs, M + 1)
    first_run_positions: dict[str, FloatArray]
    step_ms: dict[str, float]


def run_real_imu(sequence: str | Path, cfg: RealImuConfig | None = None) -> RealImuResult:
    """Vision only, Pareto and the two SC-KF variants on the real IMU."""
    cfg = cfg or RealImuConfig()
    data = load_real_imu(sequence, cfg.samples_per_frame, cfg.rest_speed)
    meas, frames = real_imu_measurements(data, cfg)
    bias = np.full(3, cfg.vision_bias)
    est: dict[str, Estimate] = {
        "vision": vision_only(meas),
        "pareto": run_pareto(meas, initial_position=frames[0]),
        "sckf": run_sckf(meas, 0.0, cfg.sckf_bias_prior_std, initial_position=frames[0]),
        "sckf_known": run_sckf(meas, bias, cfg.sckf_known_bias_std, initial_position=frames[0]),
    }
    est["vision"].positions += frames[0]
    norms = {k: error_norms(e, frames) for k, e in est.items()}
    return RealImuResult(
        config=cfg,
        data=data,
        t_frames=np.arange(meas.frames + 1, dtype=np.float64) * cfg.samples_per_frame * meas.dt_imu,
        truth_frames=frames,
        error_norm=norms,
        first_run_positions={k: e.positions[0] for k, e in est.items()},
        step_ms={
            k: float(np.median(e.step_seconds) * 1e3 / meas.batch)
            for k, e in est.items()
            if k != "vision"
        },
    )


def real_imu_table(results: list[RealImuResult]) -> TableData:
    """Mean error norm, RMSE and final error (m) of every method and visual bias, mean ±
    std over the noise draws."""
    header = ["b_V [mm]", "Method", "mean error norm [m]", "RMSE [m]", "final error [m]"]
    rows = []
    for res in results:
        for key, e in res.error_norm.items():
            mean, rmse, final = e.mean(axis=1), np.sqrt(np.mean(e**2, axis=1)), e[:, -1]
            cells = [f"{v.mean():.4f} ± {v.std():.4f}" for v in (mean, rmse, final)]
            rows.append([f"{res.config.vision_bias * 1e3:+.2f}", METHOD_LABELS[key]] + cells)
    cfg, d = results[0].config, results[0].data
    rate = 1.0 / (d.t[1] - d.t[0]) / cfg.samples_per_frame
    title = (
        f"Real IMU, EuRoC V1_01_easy ({results[0].t_frames[-1]:.0f} s, {rate:.0f} Hz vision, "
        f"dropout {cfg.dropout:.0%}, {cfg.runs} noise draws)"
    )
    return TableData("table_euroc_v101", title, header, rows)


def plot_real_imu(res: RealImuResult, out_dir: Path) -> list[Path]:
    """Error norms over time and the top view of the paths (first draw) of one run."""
    plt = pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    styles = {
        "vision": ("tab:blue", "--"),
        "pareto": ("tab:red", "-"),
        "sckf": ("k", "-."),
        "sckf_known": ("0.5", ":"),
    }
    fig, ax = plt.subplots(figsize=(7.0, 3.8))
    for key, (color, ls) in styles.items():
        ax.plot(
            res.t_frames,
            res.error_norm[key].mean(axis=0),
            color=color,
            ls=ls,
            label=METHOD_LABELS[key],
        )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("error norm [m]")
    # the CLI runs several visual biases and plots one: the titles say which
    case = f"b_V = {res.config.vision_bias * 1e3:+.2f} mm, dropout {res.config.dropout:.0%}"
    ax.set_title(f"EuRoC V1_01_easy, real IMU: error norm, mean of draws ({case})", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    p1 = out_dir / "fig_euroc_v101_error.png"
    fig.savefig(p1, dpi=120)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(5.6, 5.6))
    ax.plot(
        res.truth_frames[:, 0],
        res.truth_frames[:, 1],
        color="tab:green",
        lw=2.0,
        label="ground truth",
    )
    for key, (color, ls) in styles.items():
        p = res.first_run_positions[key]
        ax.plot(p[:, 0], p[:, 1], color=color, ls=ls, lw=0.9, label=METHOD_LABELS[key])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"EuRoC V1_01_easy: top view, first draw ({case})", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    p2 = out_dir / "fig_euroc_v101_paths.png"
    fig.savefig(p2, dpi=120)
    plt.close(fig)
    return [p1, p2]
