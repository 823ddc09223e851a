"""Chapter 3 items: Tables 3.1-3.2 (depth in the SLAM) on generated sequences, Table 3.3
and Fig 3.10 (two vehicles, one map), SLAM and maps on the real 7-Scenes and EuRoC
frames, Tables 3.5-3.6 (planning and replanning). Each function calls the capability's
own API and report writers."""

from __future__ import annotations

import shutil
from typing import Any

import numpy as np

from mavcore.report import TableData, format_value
from mavcore.reproduce.registry import ItemContext, ItemOutput

#: The SLAM modes of Tables 3.1-3.2: RGB only, depth at the first frame, every frame, and
#: depth in tracking and bundle adjustment (mavcore's default).
SLAM_MODES = ("mono", "depth-first-frame", "depth-every-frame", "rgbd")


def _slam_run(seq: Any, mode: str, out: Any) -> dict[str, Any]:
    """One deterministic SLAM run (synchronous mapper) with its outputs in ``out``; the
    metrics of :func:`mavcore.slam.report.write_outputs` plus the RPE over 1 s at the
    map's own scale (the thesis' RGB-only column: a monocular map is not rescaled)."""
    from mavcore.eval import rpe
    from mavcore.slam import SlamConfig
    from mavcore.slam.report import write_outputs
    from mavcore.slam.run import run_slam

    config = SlamConfig(mode=mode)  # type: ignore[arg-type]
    config.mapper.synchronous = True
    run = run_slam(seq, config, progress=False)
    metrics = write_outputs(run, seq, out)
    traj = run.trajectory
    if seq.groundtruth is not None and traj.duration > 1.5:
        metrics["rpe_1s_unscaled_m"] = float(rpe(seq.groundtruth, traj, 1.0, "seconds").rmse)
    return metrics


def _reduction(before: float | None, after: float | None) -> float | None:
    """Error reduction of ``after`` against ``before``, percent."""
    if before is None or after is None or before <= 0:
        return None
    return 100.0 * (1.0 - after / before)


def _mean(values: list[float | None]) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.mean(v)) if v else None


def slam_tables(ctx: ItemContext) -> ItemOutput:
    """Tables 3.1 and 3.2: every SLAM mode on the generated presets (Kinect noise)."""
    from mavcore.camera import PinholeCamera
    from mavcore.io.sequence import open_sequence
    from mavcore.synth import SynthConfig, cached_sequence
    from mavcore.synth.sequence import CameraSpec

    sequences = ctx.params["sequences"]
    results: dict[str, dict[str, dict[str, Any]]] = {}
    jobs = len(sequences) * len(SLAM_MODES)
    for s, (preset, noise) in enumerate(sequences):
        label = f"{preset} ({'Kinect noise' if noise else 'exact'})"
        ctx.advance(s * len(SLAM_MODES) / jobs, f"rendering {label}")
        config = SynthConfig(
            preset=preset, seed=0, n_frames=ctx.params["frames"], fps=ctx.params["fps"]
        )
        if ctx.params["camera_scale"] != 1.0:
            camera = PinholeCamera.preset("ros_default").scaled(ctx.params["camera_scale"])
            config = config.model_copy(update={"camera": CameraSpec.of(camera)})
        folder = cached_sequence(config if noise else config.without_noise(), progress=False)
        seq = open_sequence(folder)
        results[label] = {}
        for m, mode in enumerate(SLAM_MODES):
            ctx.advance((s * len(SLAM_MODES) + m) / jobs, f"{label} [{mode}]")
            slug = f"{preset}-{'kinect' if noise else 'exact'}"
            results[label][mode] = _slam_run(seq, mode, ctx.out / slug / mode)
    out = ItemOutput()
    rows_31, rows_32, red_31, red_32 = [], [], [], []
    for label, r in results.items():
        mono = r["mono"].get("rpe_1s_unscaled_m")
        every = r["depth-every-frame"].get("rpe_1s_unscaled_m")
        red = _reduction(mono, every)
        red_31.append(red)
        rows_31.append([label, format_value(mono), format_value(every), format_value(red, ".0f")])
        first = r["depth-first-frame"].get("ate_rmse_m")
        every_ate = r["depth-every-frame"].get("ate_rmse_m")
        red = _reduction(first, every_ate)
        red_32.append(red)
        rows_32.append(
            [label, format_value(first), format_value(every_ate)]
            + [format_value(r[m].get("ate_rmse_m")) for m in ("rgbd", "mono")]
            + [format_value(red, ".0f")]
        )
        for mode, run in r.items():
            for key in ("ate_rmse_m", "rpe_1s_unscaled_m", "tracked_fraction", "frames_per_second"):
                out.values[f"{label}.{mode}.{key}"] = run.get(key)
    avg_31, avg_32 = _mean(red_31), _mean(red_32)
    rows_31.append(["avg. reduction", "", "", format_value(avg_31, ".0f")])
    rows_32.append(["avg. reduction", "", "", "", "", format_value(avg_32, ".0f")])
    out.values["rpe_reduction_pct"] = avg_31
    out.values["ate_reduction_pct"] = avg_32
    out.values["ate_every_frame_mean_m"] = _mean(
        [r["depth-every-frame"].get("ate_rmse_m") for r in results.values()]
    )
    out.tables.append(
        TableData(
            "table3_1",
            "Table 3.1 (ours): RMSE of the translational RPE over 1 s (m/s), RGB only at its "
            "own scale against RGB+Depth (every frame)",
            ["sequence", "RGB (mono)", "RGB+Depth", "reduction %"],
            rows_31,
        )
    )
    out.tables.append(
        TableData(
            "table3_2",
            "Table 3.2 (ours): RMSE of the ATE (m; SE(3)-aligned, mono Sim(3))",
            ["sequence", "RGB+D 1st frame", "RGB+D every frame", "rgbd", "mono (Sim3)"]
            + ["reduction %"],
            rows_32,
        )
    )
    first_label = next(iter(results))
    slug = first_label.split(" ")[0] + ("-kinect" if "Kinect" in first_label else "-exact")
    for mode in SLAM_MODES:
        if (ctx.out / slug / mode / "trajectory.png").is_file():
            out.figures.append(f"{slug}/{mode}/trajectory.png")
    out.notes.append(
        "the thesis measured TUM RGB-D sequences; these are generated sequences of the "
        f"presets above ({ctx.params['frames']} frames at {ctx.params['fps']:g} Hz, camera "
        f"scale {ctx.params['camera_scale']:g} of 640x480, seed 0); the TUM sequences are "
        "not in the shared data (only a 3-frame fr1/xyz excerpt)"
    )
    return out


def cooperative(ctx: ItemContext) -> ItemOutput:
    """Table 3.3 and Fig 3.10: two vehicles, one map (generated flights coop_a-d)."""
    from mavcore.camera import PinholeCamera
    from mavcore.paths import cache_dir
    from mavcore.slam.cooperative import CooperativeSetup, run_cooperative, table_3_3

    # The rendered flights and per-run folders stay in the cache (re-used while their
    # recipe is unchanged); the report keeps the tables and the figure.
    scale = ctx.params["camera_scale"]
    work = cache_dir() / "reproduce-work" / f"cooperative-{ctx.params['frames']}-{scale:g}"
    shutil.rmtree(work / "seed-000", ignore_errors=True)  # runs of another selection
    seeds = list(range(ctx.params["seeds"]))
    experiments = tuple(ctx.params["experiments"])
    ctx.advance(0.0, f"{len(seeds)} seed(s) x {len(experiments)} experiment(s)")
    camera = PinholeCamera.preset("ros_default").scaled(scale)
    setup = CooperativeSetup(frames=ctx.params["frames"], camera=camera)
    rows = run_cooperative(work, seeds, setup, False, experiments, ctx.params["alone"])
    for name in ("table_3_3.md", "table_3_3.csv", "runs.csv", "runs.md", "fig_3_10.png"):
        if (work / name).is_file():
            shutil.copy2(work / name, ctx.out / name)
    first = _mean([r.get("ate_first_frame_m") for r in rows])
    cont = _mean([r.get("ate_continuous_m") for r in rows])
    joined = [r for r in rows if r["vehicle"] == 2]
    return ItemOutput(
        tables=[table_3_3(rows)],
        figures=["fig_3_10.png"],
        values={
            "ate_first_frame_mean_m": first,
            "ate_continuous_mean_m": cont,
            "ate_reduction_pct": _reduction(first, cont),
            "joined": sum(r.get("first_pose_frame") is not None for r in joined),
            "vehicles_2": len(joined),
        },
        notes=[
            f"generated flights {', '.join(experiments)}, {ctx.params['frames']} frames at "
            f"15 Hz, {camera.width}x{camera.height}, seeds {seeds}; the thesis flew two "
            "Hummingbirds with an ASUS Xtion"
        ],
    )


def real_slam(ctx: ItemContext) -> ItemOutput:
    """SLAM (rgbd mode) and the maps from its poses on one real sequence."""
    from mavcore.geometry import FIRST_CAMERA
    from mavcore.io.sequence import open_sequence
    from mavcore.mapping.builder import build_from_sequence
    from mavcore.slam import SlamConfig
    from mavcore.slam.report import write_outputs
    from mavcore.slam.run import run_slam

    assert ctx.data is not None
    seq = open_sequence(ctx.data / ctx.params["dataset"], max_frames=ctx.params["frames"])
    ctx.advance(0.05, f"SLAM {len(seq)} frames")
    config = SlamConfig(mode="rgbd")
    config.mapper.synchronous = True
    run = run_slam(seq, config, progress=False)
    metrics = write_outputs(run, seq, ctx.out / "slam")
    ctx.advance(0.6, "maps")
    figures = ["slam/trajectory.png"] if (ctx.out / "slam" / "trajectory.png").is_file() else []
    if run.count("ok") >= 2:
        # The finished map's poses, in the same state as its points.
        builder = build_from_sequence(seq, run.refined_trajectory(), progress=False)
        paths = builder.write(ctx.out / "map", run.slam.points(), up=FIRST_CAMERA.up)
        figures.append(str(paths["picture"].relative_to(ctx.out)))
        metrics.update({f"map_{k}": v for k, v in builder.stats.as_dict().items()})
        # The map files are large; the report keeps the picture and the counts.
        for name in ("dense", "sparse", "occupancy", "cubes"):
            if name in paths:
                paths[name].unlink()
    keys = [
        "frames",
        "tracked_fraction",
        "lost_episodes",
        "ate_rmse_m",
        "ate_max_m",
        "rpe_frame_rmse_m",
        "frames_per_second",
        "tracking_ms_median",
        "keyframes",
        "points",
        "map_frames_taken",
        "map_points",
    ]
    rows = [[k, format_value(metrics.get(k))] for k in keys if k in metrics]
    title = f"{seq.name}: RGB-D SLAM (rgbd, synchronous mapper) and maps from its poses"
    return ItemOutput(
        tables=[TableData(f"real_{seq.name}", title, ["metric", "value"], rows)],
        figures=figures,
        values={k: metrics.get(k) for k in keys},
        notes=[f"real data: {ctx.params['dataset']} (first {len(seq)} frames)"],
    )


def _planning_values(prefix: str, results: list[Any]) -> dict[str, Any]:
    """The claims' numbers of one test or case: the mean of each thesis quantity and the
    metrics.yaml fields of its runs."""
    from mavcore.supervisor.report import metrics, run_row

    per = [run_row(r) for r in results]
    values = {f"{prefix}.{q}_mean": float(np.mean([p[q] for p in per])) for q in per[0]}
    values.update({f"{prefix}.{k}": v for k, v in metrics(results).items()})
    return values


def replan(ctx: ItemContext) -> ItemOutput:
    """Table 3.5: the 4x4x3 m room, Tests 1 and 2, a hidden obstacle found by the camera."""
    from mavcore.supervisor.report import TABLE_3_5_COLUMNS, plot_room_test, table_3_5_rows
    from mavcore.supervisor.scenarios import run_replan

    runs = ctx.params["runs"]
    rows: list[list[Any]] = []
    out = ItemOutput()
    for test in (1, 2):
        res = []
        for k in range(runs):
            ctx.advance(((test - 1) * runs + k) / (2 * runs), f"Test {test} run {k + 1}")
            res.append(run_replan(test, k))
        rows += table_3_5_rows(test, res)
        plot_room_test(ctx.out / f"paths_test{test}.png", test, res[0], 0)
        out.figures.append(f"paths_test{test}.png")
        out.values.update(_planning_values(f"test{test}", res))
    cells = [[format_value(v, ".3f") for v in row] for row in rows]
    out.tables.append(
        TableData(
            "table_3_5",
            f"Table 3.5: thesis beside ours ({runs} runs per test; s, m)",
            TABLE_3_5_COLUMNS,
            cells,
        )
    )
    return out


def wide_area(ctx: ItemContext) -> ItemOutput:
    """Table 3.6: the 100x100x50 m world, 4 / 9 obstacles, visibility 15 / 25 m."""
    from mavcore.supervisor.report import (
        TABLE_3_6_COLUMNS,
        plot_wide_area_case,
        table_3_6_rows,
    )
    from mavcore.supervisor.scenarios import THESIS_TABLE_3_6, run_wide_area

    runs = ctx.params["runs"]
    rows: list[list[Any]] = []
    out = ItemOutput()
    cases = [c for c in THESIS_TABLE_3_6 if c in ctx.params["cases"]]
    for c, case in enumerate(cases):
        res = []
        for k in range(runs):
            ctx.advance((c * runs + k) / (len(cases) * runs), f"{case} run {k + 1}")
            res.append(run_wide_area(case, k))
        rows += table_3_6_rows(case, res)
        if c == 0:
            plot_wide_area_case(ctx.out / f"paths_{case}.png", case, res[0])
            out.figures.append(f"paths_{case}.png")
        out.values.update(_planning_values(case, res))
    cells = [[format_value(v, ".3f") for v in row] for row in rows]
    out.tables.append(
        TableData(
            "table_3_6",
            f"Table 3.6: thesis beside ours ({runs} runs per case; s, m)",
            TABLE_3_6_COLUMNS,
            cells,
        )
    )
    return out
