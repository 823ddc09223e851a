"""The cooperative-mapping experiments of thesis 3.4 (Fig 3.10, Table 3.3) on generated
two-vehicle flights (:mod:`mavcore.synth` presets ``coop_a`` ... ``coop_d``): vehicle 1
starts the map, vehicle 2 joins it by relocalization; each pair is tracked with depth
at the first frame only and with continuous depth, and each vehicle alone."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mavcore.camera import PinholeCamera
from mavcore.geometry import invert_pose, rotation_angle
from mavcore.io.sequence import RgbdSequence, open_sequence
from mavcore.io.trajectory import Trajectory
from mavcore.report import TableData
from mavcore.slam.config import SlamConfig
from mavcore.slam.report import shared_frame_ate, tracking_summary, write_vehicle_outputs
from mavcore.slam.run import VehiclesRun, run_slam_vehicles
from mavcore.slam.system import Slam

EXPERIMENTS = ("coop_a", "coop_b", "coop_c", "coop_d")

#: Thesis Table 3.3, RMSE of the ATE (m): (experiment, vehicle) -> (depth at the first
#: frame only, continuous depth).
THESIS_TABLE_3_3: dict[tuple[int, int], tuple[float, float]] = {
    (1, 1): (0.070783, 0.057762),
    (1, 2): (0.058007, 0.048910),
    (2, 1): (0.086844, 0.084125),
    (2, 2): (0.07817, 0.056320),
    (3, 1): (0.091035, 0.080299),
    (3, 2): (0.107347, 0.086656),
    (4, 1): (0.0710701, 0.053526),
    (4, 2): (0.073651, 0.063978),
}

#: The thesis' two columns and the SLAM modes that produce them.
MODES = {"first_frame": "depth-first-frame", "continuous": "rgbd"}

# A view "overlaps the map" once it is this close to a view vehicle 1 had earlier.
_OVERLAP_M, _OVERLAP_DEG = 0.25, 10.0
# A joining pose farther than this from the truth is a wrong registration (issue target).
_WRONG_M, _WRONG_DEG = 0.10, 5.0


@dataclass(frozen=True)
class CooperativeSetup:
    """Rendering of the experiments: a 320x240 Kinect-like camera at 15 Hz keeps one
    seed (8 sequences of 14 s) to a few minutes of rendering on two cores."""

    frames: int = 210
    fps: float = 15.0
    camera: PinholeCamera = PinholeCamera.preset("ros_default").scaled(0.5)


def generate_experiment(name: str, seed: int, out: Path, setup: CooperativeSetup) -> Path:
    """The two-vehicle folder of experiment ``name`` (kept when already rendered from
    the same recipe)."""
    from mavcore.synth import generate_sequence
    from mavcore.synth.sequence import RECIPE_FILE, SynthConfig, read_recipe

    folder = out / f"seed-{seed:03d}" / name
    wanted = SynthConfig(preset=name, seed=seed, n_frames=setup.frames, fps=setup.fps).model_copy(
        update={"camera": _camera_spec(setup.camera)}
    )
    if (folder / RECIPE_FILE).is_file():
        try:
            if read_recipe(folder)[0].digest() == wanted.digest():
                return folder
        except (ValueError, OSError):
            pass
    return generate_sequence(name, folder, config=wanted, overwrite=True)


def _camera_spec(camera: PinholeCamera):
    from mavcore.synth.sequence import CameraSpec

    return CameraSpec.of(camera)


def first_overlap_frame(joiner: RgbdSequence, mapper: RgbdSequence) -> int | None:
    """The first frame of ``joiner`` whose true camera pose is within 25 cm and 10 deg
    of a pose ``mapper`` had at an earlier time (ground truth; None if never)."""
    assert joiner.groundtruth is not None and mapper.groundtruth is not None
    T_mapper = mapper.groundtruth.interpolate(mapper.timestamps)
    for k, (t, T) in enumerate(
        zip(joiner.timestamps, joiner.groundtruth.interpolate(joiner.timestamps))
    ):
        earlier = T_mapper[mapper.timestamps < t]
        if not len(earlier):
            continue
        close = np.linalg.norm(earlier[:, :3, 3] - T[:3, 3], axis=1) < _OVERLAP_M
        for E in earlier[close]:
            if np.rad2deg(rotation_angle(E[:3, :3].T @ T[:3, :3])) < _OVERLAP_DEG:
                return k
    return None


def join_errors(
    run: VehiclesRun, seqs: list[RgbdSequence], frames: int = 10
) -> tuple[float, float]:
    """Largest position (m) and rotation (deg) error of vehicle 2's first ``frames``
    tracked poses in the ground-truth frame placed by vehicle 1's first tracked pose
    (no fit: a wrong registration cannot hide in an alignment, and a short or straight
    vehicle-1 path cannot make one ill-posed)."""
    gt1, gt2 = seqs[0].groundtruth, seqs[1].groundtruth
    assert gt1 is not None and gt2 is not None
    anchor = next(e for e in run.runs[0].estimates if e.ok)
    T_gt_world = gt1.interpolate(np.array([anchor.timestamp]))[0] @ invert_pose(anchor.T_world_cam)
    first = [e for e in run.runs[1].estimates if e.ok][:frames]
    worst_m, worst_deg = 0.0, 0.0
    for e in first:
        truth = gt2.interpolate(np.array([e.timestamp]))[0]
        T = T_gt_world @ e.T_world_cam
        worst_m = max(worst_m, float(np.linalg.norm(T[:3, 3] - truth[:3, 3])))
        angle = rotation_angle(truth[:3, :3].T @ T[:3, :3])
        worst_deg = max(worst_deg, float(np.rad2deg(angle)))
    return worst_m, worst_deg


def keyframes_ate(slam: Slam, gt: Trajectory, tracker: int) -> float | None:
    """ATE of the keyframes tracker ``tracker`` added, at their poses in the final map
    (after the mapper's latest bundle adjustment; None for fewer than 3): the map's
    own accuracy where that vehicle flew, which its online poses only approach."""
    from mavcore.eval import ate

    mine = sorted((k for k in slam.keyframes() if k.tracker == tracker), key=lambda k: k.timestamp)
    if len(mine) < 3:
        return None
    stamps = np.array([k.timestamp for k in mine])
    return float(ate(gt, Trajectory(stamps, np.array([k.T_world_cam for k in mine]))).rmse)


def _ate_over(gt: Trajectory, traj: Trajectory, frames: Trajectory) -> float | None:
    """ATE of ``traj`` over the frames ``frames`` has too (None for fewer than 3)."""
    from mavcore.eval import ate

    common = np.isin(traj.timestamps, frames.timestamps)
    if common.sum() < 3:
        return None
    return float(ate(gt, Trajectory(traj.timestamps[common], traj.poses[common])).rmse)


def _track_alone(
    seq: RgbdSequence, config: SlamConfig, together: Trajectory
) -> tuple[dict[str, float | None], VehiclesRun]:
    """``seq`` tracked alone: its ATE over all its tracked frames and over those the
    cooperative run tracked too (``together``: a joining vehicle has no pose before
    it joins, while alone it starts its own map at its first frame, so only the
    common frames compare the two trajectories' quality), the same for its refined
    trajectory (:meth:`SlamRun.refined_trajectory`), its final keyframes' ATE; and the
    run (its map)."""
    from mavcore.eval import ate

    run = run_slam_vehicles([seq], config, progress=False)
    traj: Trajectory = run.runs[0].trajectory
    out: dict[str, float | None] = dict.fromkeys(
        (
            "ate_alone_m",
            "ate_alone_same_frames_m",
            "ate_refined_alone_same_frames_m",
            "ate_keyframes_alone_m",
        )
    )
    if seq.groundtruth is not None and len(traj) >= 3:
        out["ate_alone_m"] = float(ate(seq.groundtruth, traj).rmse)
        out["ate_alone_same_frames_m"] = _ate_over(seq.groundtruth, traj, together)
        out["ate_refined_alone_same_frames_m"] = _ate_over(
            seq.groundtruth, run.runs[0].refined_trajectory(), together
        )
        out["ate_keyframes_alone_m"] = keyframes_ate(run.slam, seq.groundtruth, 0)
    return out, run


def join_finished_map(
    seqs: list[RgbdSequence], finished: VehiclesRun, together: Trajectory | None = None
) -> dict[str, float | None]:
    """Vehicle 2 (``seqs[1]``) joining the map vehicle 1 (``seqs[0]``) built alone over
    its whole flight (``finished``, the alone run): its ATE (over the frames of
    ``together``, the cooperative run, when given: what is left of the gap to "alone"
    once the map it joins is complete, the drift of the map it inherits rather than
    the map's being built while it flies), and its join error as :func:`join_errors`
    measures it (on a complete map a vehicle can join from farther, e.g. its pad)."""
    joiner = seqs[1]
    out: dict[str, float | None] = dict.fromkeys(
        ("ate_on_finished_map_m", "finished_join_error_m", "finished_join_error_deg")
    )
    if joiner.groundtruth is None or seqs[0].groundtruth is None:
        return out
    run = run_slam_vehicles([joiner], slam=finished.slam, progress=False)
    traj = run.runs[0].trajectory
    out["ate_on_finished_map_m"] = _ate_over(joiner.groundtruth, traj, together or traj)
    if any(e.ok for e in run.runs[0].estimates):
        both = VehiclesRun(finished.slam, [finished.runs[0], run.runs[0]], 0.0)
        out["finished_join_error_m"], out["finished_join_error_deg"] = join_errors(both, seqs)
    return out


def run_experiment(
    name: str, folder: Path, out: Path, seed: int, alone: bool = True
) -> list[dict[str, Any]]:
    """Both modes on one experiment (outputs of the continuous-depth run in ``out``);
    one row per vehicle."""
    seqs = [open_sequence(folder / "vehicle1"), open_sequence(folder / "vehicle2")]
    rows: list[dict[str, Any]] = [
        {"experiment": EXPERIMENTS.index(name) + 1, "name": name, "seed": seed, "vehicle": v + 1}
        for v in range(2)
    ]
    overlap = first_overlap_frame(seqs[1], seqs[0])
    together: list[Trajectory] = []
    for column, mode in MODES.items():
        config = SlamConfig(mode=mode)  # type: ignore[arg-type]
        # Deterministic: the same seed, the same table (a field generated from C++).
        config.mapper.synchronous = True
        run = run_slam_vehicles(seqs, config, progress=False)
        metrics = write_vehicle_outputs(run, seqs, out / f"{name}-{column}", save_map=False)
        for v, (row, m) in enumerate(zip(rows, metrics["vehicles"].values())):
            row[f"ate_{column}_m"] = m.get("ate_rmse_m")
            row[f"ate_shared_{column}_m"] = m.get("ate_shared_frame_m")
            row[f"tracked_{column}"] = round(
                tracking_summary(run.runs[v].estimates)["tracked_fraction"], 3
            )
            if column == "continuous":
                row["first_pose_frame"] = m["first_pose_frame"]
                row["first_pose_s"] = m["first_pose_s"]
                row["recovered_by"] = (
                    next((e.recovered_by for e in run.runs[v].estimates if e.ok), "none")
                    if v == 1
                    else "map start"
                )
        if column == "continuous":
            together = [r.trajectory for r in run.runs]
            for v, (row, seq) in enumerate(zip(rows, seqs)):
                if seq.groundtruth is not None:
                    row["ate_keyframes_m"] = keyframes_ate(run.slam, seq.groundtruth, v)
                    row["ate_refined_m"] = _ate_over(
                        seq.groundtruth, run.runs[v].refined_trajectory(), together[v]
                    )
            rows[1]["first_overlap_frame"] = overlap
            first = rows[1]["first_pose_frame"]
            rows[1]["join_frames"] = (
                first - overlap if first is not None and overlap is not None else None
            )
            rows[1]["join_error_m"], rows[1]["join_error_deg"] = join_errors(run, seqs)
    if alone:
        alone_config = SlamConfig(mode="rgbd")
        alone_config.mapper.synchronous = True
        alone_runs = []
        for v, seq in enumerate(seqs):
            measured, alone_run = _track_alone(seq, alone_config, together[v])
            rows[v].update(measured)
            alone_runs.append(alone_run)
        rows[1].update(join_finished_map(seqs, alone_runs[0], together[1]))
    return rows


def _seed_experiment(
    name: str, seed: int, out: Path, setup: CooperativeSetup, alone: bool
) -> list[dict[str, Any]]:
    """Render (or re-use) one experiment of one seed and run it: one worker's task."""
    folder = generate_experiment(name, seed, out / "data", setup)
    return run_experiment(name, folder, out / f"seed-{seed:03d}", seed, alone)


def run_cooperative(
    out: Path,
    seeds: list[int],
    setup: CooperativeSetup | None = None,
    progress: bool = True,
    experiments: tuple[str, ...] = EXPERIMENTS,
    alone: bool = True,
    jobs: int = 1,
) -> list[dict[str, Any]]:
    """Every experiment (of ``experiments``) for every seed; writes ``runs.csv`` (one row
    per run and vehicle), ``table_3_3.md``/``.csv`` (seed means beside the thesis) and
    ``fig_3_10.png``. ``alone``: also track each vehicle alone (the "alone" column).
    ``jobs`` > 1 runs (seed, experiment) pairs in that many worker processes; every run
    is deterministic (synchronous mapper), so the rows do not depend on ``jobs``."""
    from mavcore.report import progress_bar

    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    setup = setup or CooperativeSetup()
    tasks = [(name, seed) for seed in seeds for name in experiments]
    results: dict[tuple[str, int], list[dict[str, Any]]] = {}
    with progress_bar(progress) as bar:
        task = bar.add_task("scenario cooperative", total=len(tasks))
        if jobs == 1:
            for name, seed in tasks:
                bar.update(task, description=f"cooperative seed {seed} {name}")
                results[name, seed] = _seed_experiment(name, seed, out, setup, alone)
                bar.advance(task)
        else:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor, as_completed

            # spawn: the workers must not inherit the parent's threads (rich, OpenCV).
            context = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(jobs, mp_context=context) as pool:
                futures = {
                    pool.submit(_seed_experiment, name, seed, out, setup, alone): (name, seed)
                    for name, seed in tasks
                }
                for future in as_completed(futures):
                    name, seed = futures[future]
                    results[name, seed] = future.result()
                    bar.update(task, description=f"cooperative seed {seed} {name} done")
                    bar.advance(task)
    rows = [row for key in tasks for row in results[key]]
    # Vehicle 2's rows have the joining columns too: one header for all.
    keys = list(dict.fromkeys(k for r in rows for k in r))
    full = [{k: r.get(k) for k in keys} for r in rows]
    TableData.from_dicts("runs", "every run, one row per vehicle", full, ".4g").write(out)
    table_3_3(rows).write(out)
    plot_fig_3_10(out / f"seed-{seeds[0]:03d}", out / "fig_3_10.png", experiments)
    return rows


def _mean(values: list[Any]) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.mean(v)) if v else None


def _ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b else None


def _wrong_joins(rows: list[dict[str, Any]], error: str) -> int:
    """Rows whose join error (``<error>_m``, ``<error>_deg``) is a wrong registration."""
    return sum(
        (r.get(f"{error}_m") or 0.0) > _WRONG_M or (r.get(f"{error}_deg") or 0.0) > _WRONG_DEG
        for r in rows
    )


def table_3_3(rows: list[dict[str, Any]]) -> TableData:
    """Thesis Table 3.3 beside ours (means over the seeds), with vehicle 2's joining."""
    out = []
    for (exp, vehicle), (thesis_first, thesis_cont) in THESIS_TABLE_3_3.items():
        mine = [r for r in rows if r["experiment"] == exp and r["vehicle"] == vehicle]
        if not mine:
            continue
        joiners = [r for r in mine if vehicle == 2]
        joins = [r.get("join_frames") for r in joiners]
        errors_m = [r["join_error_m"] for r in joiners if r.get("join_error_m") is not None]
        errors_deg = [r["join_error_deg"] for r in joiners if r.get("join_error_deg") is not None]
        out.append(
            {
                "experiment": exp,
                "vehicle": vehicle,
                "seeds": len(mine),
                "thesis 1 fr. [m]": thesis_first,
                "thesis RGB+Depth [m]": thesis_cont,
                "ours 1 fr. [m]": _mean([r.get("ate_first_frame_m") for r in mine]),
                "ours RGB+Depth [m]": _mean([r.get("ate_continuous_m") for r in mine]),
                "ours shared frame [m]": _mean([r.get("ate_shared_continuous_m") for r in mine]),
                "alone [m]": _mean([r.get("ate_alone_m") for r in mine]),
                # Alone over the frames tracked together (vehicle 2 before joining has
                # no pose): what the "within 10 % of alone" compares with.
                "alone, same frames [m]": _mean([r.get("ate_alone_same_frames_m") for r in mine]),
                "together / alone": _ratio(
                    _mean([r.get("ate_continuous_m") for r in mine]),
                    _mean([r.get("ate_alone_same_frames_m") for r in mine]),
                ),
                # Vehicle 2 on vehicle 1's map once it is complete (same frames): the part
                # of the gap that is the drift of the map it inherits.
                "on finished map [m]": _mean([r.get("ate_on_finished_map_m") for r in mine]),
                # The same frames at their poses in the finished map (each frame moved
                # with the keyframe it was tracked against), together and alone.
                "refined [m]": _mean([r.get("ate_refined_m") for r in mine]),
                "refined alone, same frames [m]": _mean(
                    [r.get("ate_refined_alone_same_frames_m") for r in mine]
                ),
                "refined together / alone": _ratio(
                    _mean([r.get("ate_refined_m") for r in mine]),
                    _mean([r.get("ate_refined_alone_same_frames_m") for r in mine]),
                ),
                # The vehicle's keyframes in the final map, together and alone.
                "keyframes [m]": _mean([r.get("ate_keyframes_m") for r in mine]),
                "keyframes alone [m]": _mean([r.get("ate_keyframes_alone_m") for r in mine]),
                "wrong joins on finished map": _wrong_joins(joiners, "finished_join_error")
                if vehicle == 2 and any("finished_join_error_m" in r for r in joiners)
                else "-",
                "first pose [s]": _mean([r.get("first_pose_s") for r in mine]),
                "join frames (max)": max((j for j in joins if j is not None), default=None),
                "joined": f"{sum(j is not None for j in joins)}/{len(joins)}"
                if vehicle == 2
                else "-",
                # Issue target: tracked within 1 frame of the first overlapping view,
                # and no joining pose off by more than 10 cm / 5 deg.
                "joined within 1 frame": f"{sum(j is not None and j <= 1 for j in joins)}"
                f"/{len(joins)}"
                if vehicle == 2
                else "-",
                "join error max [m]": max(errors_m, default=None),
                "join error max [deg]": max(errors_deg, default=None),
                "wrong joins": _wrong_joins(joiners, "join_error") if vehicle == 2 else "-",
            }
        )
    return TableData.from_dicts(
        "table_3_3",
        "Table 3.3: RMSE of the ATE, depth at the first frame (1 fr.) and continuously",
        out,
        ".4f",
    )


def plot_fig_3_10(seed_dir: Path, path: Path, experiments: tuple[str, ...] = EXPERIMENTS) -> Path:
    """Fig 3.10: a top view per experiment of both vehicles (continuous depth), the
    tracked positions over the ground truth."""
    from mavcore.io.trajectory import read_tum_trajectory
    from mavcore.report import pyplot

    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 10))
    data = seed_dir.parent / "data" / seed_dir.name
    for ax, name in zip(axes.flat, experiments):
        gts: list[Trajectory] = []
        trajs: list[Trajectory] = []
        for v in range(2):
            gt = open_sequence(data / name / f"vehicle{v + 1}").groundtruth
            assert gt is not None  # generated sequences have ground truth
            gts.append(gt)
            trajs.append(
                read_tum_trajectory(
                    seed_dir / f"{name}-continuous" / f"vehicle{v + 1}" / "trajectory.txt"
                )
            )
        # Both in the ground-truth frame placed by vehicle 1 (the map's frame).
        shared = shared_frame_ate(gts[:1], trajs[:1])
        for v, (colour, style) in enumerate((("tab:blue", "-"), ("tab:green", "--"))):
            gt, traj = gts[v], trajs[v]
            ax.plot(gt.positions[:, 0], gt.positions[:, 1], "k" + style, lw=1.0)
            if len(traj):
                xyz = traj.positions @ shared.R.T + shared.t
                ax.plot(xyz[:, 0], xyz[:, 1], style, color=colour, lw=1.2, label=f"vehicle {v + 1}")
                ax.plot(xyz[0, 0], xyz[0, 1], "o", color=colour)
        ax.set_title(f"({'abcd'[EXPERIMENTS.index(name)]}) {name}")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
