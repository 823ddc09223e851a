"""Kidnapped-camera trials (thesis 3.1.3, relocalization): the generated ``kidnap``
sequences map part of the room, then cover the lens while the camera is carried to
another view of the mapped part. A trial measures how many frames after the blackout
the SLAM needs to publish a pose again, whether that pose (or any later one) is wrong,
and how long the relocalization took.

A published pose is *wrong* when it is more than 10 cm or 5 degrees from the ground
truth, the SLAM's world being aligned to the ground truth (SE(3)) on the frames before
the blackout only, so that the recovery itself does not enter the alignment."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mavcore.eval import ate
from mavcore.geometry import rotation_angle
from mavcore.io.sequence import open_sequence
from mavcore.io.trajectory import Trajectory
from mavcore.slam.config import SlamConfig
from mavcore.slam.run import run_slam

#: A recovered pose farther than this from the truth is a wrong one (the issue's rule).
WRONG_TRANSLATION_M = 0.10
WRONG_ROTATION_DEG = 5.0


@dataclass
class KidnapTrial:
    """One kidnap sequence tracked: recovery after the blackout and pose errors."""

    folder: str
    seed: int
    first_frame_after: int
    moved_m: float  # how far the camera was carried under cover
    turned_deg: float
    frames_to_recover: int | None  # 1 = a pose on the first frame after the blackout
    recovered_by: str  # the recovery source of that first pose
    recovery_error_m: float | None
    recovery_error_deg: float | None
    published_after: int  # poses published from the blackout on
    wrong_after: int  # of which wrong
    relocalization_ms: float | None  # the recovering frame's relocalization time
    lost_before: int  # frames without a pose before the blackout (mapping phase)

    @property
    def wrong_recovery(self) -> bool:
        return self.recovery_error_m is not None and (
            self.recovery_error_m > WRONG_TRANSLATION_M
            or (self.recovery_error_deg or 0.0) > WRONG_ROTATION_DEG
        )


def run_kidnap_trial(seq_dir: Path, config: SlamConfig | None = None) -> KidnapTrial:
    """Track one generated kidnap sequence and measure its recovery."""
    from mavcore.synth.sequence import read_kidnap

    record = read_kidnap(seq_dir)
    seq = open_sequence(seq_dir)
    groundtruth = seq.groundtruth
    if groundtruth is None:
        raise ValueError(f"{seq_dir}: a kidnap trial needs the ground truth")
    run = run_slam(seq, config or SlamConfig(), progress=False)
    estimates = run.estimates
    dark_first = int(record["blackout_frames"][0])
    after = int(record["first_frame_after"])
    before = [e for e in estimates[:dark_first] if e.ok]
    if len(before) < 3:
        raise ValueError(f"{seq_dir}: only {len(before)} poses before the blackout")
    # World alignment on the mapping phase only.
    mapped = Trajectory(
        np.array([e.timestamp for e in before]), np.array([e.T_world_cam for e in before])
    )
    aligned = ate(groundtruth, mapped, align="se3").aligned
    assert aligned is not None
    T_gt_slam = aligned.poses[0] @ np.linalg.inv(mapped.poses[0])

    def errors(est_pose: np.ndarray, t: float) -> tuple[float, float]:
        T_gt = groundtruth.interpolate(t)[0]
        T = T_gt_slam @ est_pose
        return (
            float(np.linalg.norm(T[:3, 3] - T_gt[:3, 3])),
            float(np.rad2deg(rotation_angle(T[:3, :3].T @ T_gt[:3, :3]))),
        )

    first_ok = next((i for i in range(after, len(estimates)) if estimates[i].ok), None)
    published = [e for e in estimates[dark_first:] if e.ok]
    wrong = 0
    for e in published:
        dt, dr = errors(e.T_world_cam, e.timestamp)
        wrong += dt > WRONG_TRANSLATION_M or dr > WRONG_ROTATION_DEG
    trial = KidnapTrial(
        folder=seq_dir.name,
        seed=int(record.get("seed", 0)),
        first_frame_after=after,
        moved_m=float(record.get("moved_m", float("nan"))),
        turned_deg=float(record.get("turned_deg", float("nan"))),
        frames_to_recover=None if first_ok is None else first_ok - after + 1,
        recovered_by="none",
        recovery_error_m=None,
        recovery_error_deg=None,
        published_after=len(published),
        wrong_after=wrong,
        relocalization_ms=None,
        lost_before=sum(not e.ok for e in estimates[1:dark_first]),
    )
    if first_ok is not None:
        e = estimates[first_ok]
        trial.recovered_by = e.recovered_by
        trial.recovery_error_m, trial.recovery_error_deg = errors(e.T_world_cam, e.timestamp)
        trial.relocalization_ms = float(e.timings.get("relocalization_ms", 0.0))
    return trial


def kidnap_metrics(trials: list[KidnapTrial]) -> dict[str, Any]:
    """The issue's kidnap figures over the trials (metrics.yaml)."""
    n = len(trials)
    recovered = [t.frames_to_recover for t in trials if t.frames_to_recover is not None]
    reloc = [t.relocalization_ms for t in trials if t.relocalization_ms is not None]
    published = sum(t.published_after for t in trials)
    return {
        "trials": n,
        "success_within_1_frame": round(sum(k <= 1 for k in recovered) / n, 4) if n else 0.0,
        "success_within_3_frames": round(sum(k <= 3 for k in recovered) / n, 4) if n else 0.0,
        "never_recovered": n - len(recovered),
        # Recoveries whose first pose is off by > 10 cm or 5 degrees.
        "wrong_accepted_rate": round(sum(t.wrong_recovery for t in trials) / n, 4) if n else 0.0,
        # Every pose published from the blackout on, wrong by the same rule.
        "wrong_pose_rate_after": round(sum(t.wrong_after for t in trials) / published, 5)
        if published
        else 0.0,
        "relocalization_ms_p95": round(float(np.percentile(reloc, 95)), 3) if reloc else None,
        "relocalization_ms_median": round(float(np.median(reloc)), 3) if reloc else None,
        "recovery_error_m_max": round(max((t.recovery_error_m or 0.0) for t in trials), 4)
        if trials
        else None,
        "recovered_by": {
            src: sum(t.recovered_by == src for t in trials)
            for src in sorted({t.recovered_by for t in trials})
        },
    }


def kidnap_trial_rows(trials: list[KidnapTrial]) -> list[dict[str, Any]]:
    """One row per trial (trials.csv)."""
    return [asdict(t) for t in trials]


def run_kidnap_trials(
    folders: list[Path],
    config: SlamConfig | None = None,
    on_trial: Callable[[int, KidnapTrial], None] | None = None,
) -> list[KidnapTrial]:
    """Every trial in turn (``on_trial`` after each, e.g. a progress bar)."""
    trials = []
    for i, folder in enumerate(folders):
        trials.append(run_kidnap_trial(folder, config))
        if on_trial is not None:
            on_trial(i, trials[-1])
    return trials
