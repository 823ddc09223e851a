"""Trajectory evaluation through evo: ATE (absolute trajectory error, thesis (3.11))
and RPE (relative pose error, thesis (3.10)), with SE(3) or Sim(3) alignment."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from evo.core import metrics, sync
from evo.core.geometry import GeometryException
from evo.core.trajectory import PoseTrajectory3D

from mavcore.io.trajectory import Trajectory

Alignment = Literal["se3", "sim3", "none"]


def to_evo(trajectory: Trajectory) -> PoseTrajectory3D:
    """An evo trajectory with the same timestamps and poses."""
    return PoseTrajectory3D(
        poses_se3=list(trajectory.poses), timestamps=trajectory.timestamps.copy()
    )


def from_evo(trajectory: PoseTrajectory3D) -> Trajectory:
    return Trajectory(np.asarray(trajectory.timestamps), np.asarray(trajectory.poses_se3))


@dataclass
class ErrorStatistics:
    """Statistics of per-pose translation errors (metres)."""

    rmse: float
    mean: float
    median: float
    std: float
    max: float
    count: int
    errors: np.ndarray = field(repr=False)

    @classmethod
    def from_metric(cls, metric: metrics.PE) -> ErrorStatistics:
        s = metric.get_all_statistics()
        err = np.asarray(metric.error)
        return cls(
            float(s["rmse"]),
            float(s["mean"]),
            float(s["median"]),
            float(s["std"]),
            float(s["max"]),
            int(len(err)),
            err,
        )


@dataclass
class AteResult(ErrorStatistics):
    """ATE statistics plus the alignment applied to the estimate."""

    aligned: Trajectory | None = field(default=None, repr=False)
    timestamps: np.ndarray | None = field(default=None, repr=False)
    scale: float = 1.0


def _associate(
    gt: Trajectory, est: Trajectory, max_dt: float
) -> tuple[PoseTrajectory3D, PoseTrajectory3D]:
    if not max_dt > 0:
        raise ValueError(f"max_dt must be positive, got {max_dt} s")
    for name, traj in (("ground truth", gt), ("estimate", est)):
        if len(traj) < 2:
            raise ValueError(f"the {name} has {len(traj)} poses: at least 2 are needed")
    try:
        ref, estimate = sync.associate_trajectories(to_evo(gt), to_evo(est), max_diff=max_dt)
    except sync.SyncException:
        ref = None
    if ref is None or ref.num_poses < 2:
        raise ValueError(
            f"fewer than 2 estimated poses lie within {max_dt} s of a ground-truth pose: "
            "check timestamps (same clock? seconds?)"
        )
    return ref, estimate


def _align(estimate: PoseTrajectory3D, ref: PoseTrajectory3D, with_scale: bool) -> float:
    """Umeyama alignment of ``estimate`` onto ``ref`` in place; returns the scale."""
    try:
        _, _, scale = estimate.align(ref, correct_scale=with_scale)
    except GeometryException as exc:
        raise ValueError(
            f"cannot align the estimate to the ground truth ({exc}): the positions are degenerate "
            "(a point or a straight line); use align='none'"
        ) from None
    return float(scale)


def ate(
    gt: Trajectory, est: Trajectory, align: Alignment = "se3", max_dt: float = 0.02
) -> AteResult:
    """Absolute trajectory error of the translation after aligning ``est`` to ``gt``:
    rigid (``se3``), similarity for scale-free monocular estimates (``sim3``), or none."""
    if align not in ("se3", "sim3", "none"):
        raise ValueError(f"align must be 'se3', 'sim3' or 'none', got {align!r}")
    ref, estimate = _associate(gt, est, max_dt)
    estimate = copy.deepcopy(estimate)
    scale = 1.0
    if align != "none":
        scale = _align(estimate, ref, align == "sim3")
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, estimate))
    stats = ErrorStatistics.from_metric(ape)
    return AteResult(
        **vars(stats),
        aligned=from_evo(estimate),
        timestamps=np.asarray(ref.timestamps),
        scale=float(scale),
    )


def rpe(
    gt: Trajectory,
    est: Trajectory,
    delta: float = 1.0,
    unit: Literal["frames", "seconds"] = "frames",
    max_dt: float = 0.02,
    scale_align: bool = False,
) -> ErrorStatistics:
    """Relative pose error (3.10) of the translation over ``delta`` frames or seconds
    (Sim(3)-scaled first when ``scale_align``, for monocular estimates).

    A delta in seconds pairs each estimated pose with the one nearest ``delta`` s later
    (within 10 % of delta, evo's tolerance for path deltas), as the TUM benchmark does;
    evo pairs only by frame count, which spans more than ``delta`` across dropped frames.
    Each pair's error matrix is evo's ``RPE.rpe_base``."""
    if unit not in ("frames", "seconds"):
        raise ValueError(f"unit must be 'frames' or 'seconds', got {unit!r}")
    ref, estimate = _associate(gt, est, max_dt)
    if scale_align:
        estimate = copy.deepcopy(estimate)
        _align(estimate, ref, True)
    if unit == "seconds":
        return _rpe_over_time(ref, estimate, float(delta))
    frames = int(delta)
    if frames >= ref.num_poses:
        raise ValueError(f"RPE delta of {delta} {unit} spans more than the {ref.num_poses} poses")
    rel = metrics.RPE(
        metrics.PoseRelation.translation_part,
        delta=frames,
        delta_unit=metrics.Unit.frames,
        all_pairs=True,
    )
    rel.process_data((ref, estimate))
    return ErrorStatistics.from_metric(rel)


def _rpe_over_time(
    ref: PoseTrajectory3D, estimate: PoseTrajectory3D, delta_s: float
) -> ErrorStatistics:
    if delta_s <= 0:
        raise ValueError(f"RPE delta must be positive, got {delta_s} s")
    t = np.asarray(estimate.timestamps, dtype=float)
    target = t + delta_s
    after = np.clip(np.searchsorted(t, target), 1, len(t) - 1)
    nearest = np.where(np.abs(t[after - 1] - target) <= np.abs(t[after] - target), after - 1, after)
    indices = np.arange(len(t))
    # Past the last pose the "nearest" one is the last, a shorter interval: not a pair.
    inside = target <= t[-1] + 0.5 * float(np.median(np.diff(t)))
    ok = inside & (nearest > indices) & (np.abs(t[nearest] - target) <= 0.1 * delta_s)
    if not np.any(ok):
        raise ValueError(
            f"no pair of estimated poses {delta_s} s apart (within 10 %): the estimate spans "
            f"{t[-1] - t[0]:.2f} s"
        )
    Q, P = ref.poses_se3, estimate.poses_se3
    errors = np.array(
        [
            np.linalg.norm(metrics.RPE.rpe_base(Q[i], Q[j], P[i], P[j])[:3, 3])
            for i, j in zip(indices[ok], nearest[ok])
        ]
    )
    return ErrorStatistics(
        float(np.sqrt(np.mean(errors**2))),
        float(np.mean(errors)),
        float(np.median(errors)),
        float(np.std(errors)),
        float(np.max(errors)),
        int(len(errors)),
        errors,
    )


@dataclass
class Evaluation:
    ate: AteResult
    rpe_frame: ErrorStatistics
    rpe_second: ErrorStatistics | None
    alignment: Alignment

    def rows(self) -> list[tuple[str, float, float, float, float, int]]:
        out = [
            ("ATE", self.ate.rmse, self.ate.mean, self.ate.median, self.ate.max, self.ate.count),
            (
                "RPE / frame",
                self.rpe_frame.rmse,
                self.rpe_frame.mean,
                self.rpe_frame.median,
                self.rpe_frame.max,
                self.rpe_frame.count,
            ),
        ]
        if self.rpe_second is not None:
            r = self.rpe_second
            out.append(("RPE / second", r.rmse, r.mean, r.median, r.max, r.count))
        return out


def evaluate(
    gt: Trajectory, est: Trajectory, align: Alignment = "se3", max_dt: float = 0.02
) -> Evaluation:
    """ATE and RPE (per frame, and per second when the estimate spans more than 1 s)."""
    a = ate(gt, est, align, max_dt)
    scale = align == "sim3"
    r1 = rpe(gt, est, 1, "frames", max_dt, scale_align=scale)
    r2 = None
    if est.duration > 1.5:
        r2 = rpe(gt, est, 1.0, "seconds", max_dt, scale_align=scale)
    return Evaluation(a, r1, r2, align)


def plot_evaluation(gt: Trajectory, result: AteResult, path: str | Path, title: str = "") -> Path:
    """PNG: top view (x-y) of ground truth and aligned estimate, and x/y/z over time."""
    from mavcore.report import pyplot

    plt = pyplot()

    path = Path(path)
    est = result.aligned
    assert est is not None
    fig = plt.figure(figsize=(12, 6))
    ax = fig.add_subplot(1, 2, 1)
    ax.plot(gt.positions[:, 0], gt.positions[:, 1], "k-", lw=1.5, label="ground truth")
    ax.plot(est.positions[:, 0], est.positions[:, 1], "r-", lw=1.0, label="estimate (aligned)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend()
    ax.set_title(f"top view  ATE RMSE {result.rmse * 100:.2f} cm")
    t0 = gt.timestamps[0]
    for k, name in enumerate("xyz"):
        axk = fig.add_subplot(3, 2, 2 * (k + 1))
        axk.plot(gt.timestamps - t0, gt.positions[:, k], "k-", lw=1.2)
        axk.plot(est.timestamps - t0, est.positions[:, k], "r-", lw=0.9)
        axk.set_ylabel(f"{name} [m]")
        if k == 2:
            axk.set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


__all__ = [
    "ate",
    "rpe",
    "evaluate",
    "Evaluation",
    "AteResult",
    "ErrorStatistics",
    "plot_evaluation",
    "to_evo",
    "from_evo",
]
