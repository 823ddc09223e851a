"""Chapter 2 items: Fig 2.5 (closed-form absolute-scale velocity), Figs 2.8-2.12 (the
flow-navigation corridor), Figs 2.16-2.18 (IBVS grasping) and the real EuRoC IMU check of
(2.11)-(2.12). Each function calls the capability's own API and report writers."""

from __future__ import annotations

from typing import Any

from mavcore.report import TableData, format_value
from mavcore.reproduce.registry import ItemContext, ItemOutput


def metric_columns(name: str, title: str, metrics: dict[str, dict[str, Any]]) -> TableData:
    """One row per metric, one column per run (the runs' metric dictionaries)."""
    runs = list(metrics)
    keys = list(dict.fromkeys(k for m in metrics.values() for k in m))
    rows = [[k] + [format_value(metrics[r].get(k), ".3f") for r in runs] for k in keys]
    return TableData(name, title, ["metric", *[r.replace("_", " ") for r in runs]], rows)


def velocity(ctx: ItemContext) -> ItemOutput:
    """Fig 2.5: the closed-form velocity for (n_s, n_f) = (2,1), (2,2), (3,1)."""
    from mavcore.flow.plots import plot_velocity_cases
    from mavcore.flow.velocity_scenario import VelocityScenarioConfig, run_velocity_scenario

    cfg = VelocityScenarioConfig(seeds=ctx.params["seeds"])
    results = run_velocity_scenario(cfg, progress=lambda f: ctx.advance(f, "cases"))
    rows = [r.summary() for r in results]
    plot_velocity_cases(results, ctx.out / "fig2_5_velocity_cases.png")
    title = f"Fig 2.5: closed-form velocity error, {cfg.seeds} trajectories x 10 s (m/s)"
    return ItemOutput(
        tables=[TableData.from_dicts("fig2_5", title, rows, ".3g")],
        figures=["fig2_5_velocity_cases.png"],
        values={f"rmse_mps[{r['case']}]": r["rmse_mps"] for r in rows},
        notes=["the thesis gives Fig 2.5 as curves only (no numbers to compare)"],
    )


#: Corridor -> the thesis figures its outputs stand for.
CORRIDOR_FIGURES = {
    "thesis": {"path.png": "Fig 2.8", "speed.png": "Fig 2.9"},
    "narrow": {
        "path.png": "Fig 2.10",
        "speed.png": "Fig 2.11",
        "direction_correction.png": "Fig 2.12",
    },
}


def corridor(ctx: ItemContext) -> ItemOutput:
    """Figs 2.8-2.12: the 25 m corridor and the narrow one, each flown with and without
    the motion-direction correction (2.20)-(2.21)."""
    from mavcore.flow.corridor import CorridorConfig, run_corridor
    from mavcore.flow.report import write_corridor_outputs

    out = ItemOutput()
    done, total = 0, 3 + int(ctx.params["compare_thesis_corridor"])
    for name in CORRIDOR_FIGURES:
        runs = []
        # Quick runs may leave out the thesis corridor's run without the correction
        # (no claim reads it); Figs 2.10-2.12 compare both in the narrow corridor.
        both = name == "narrow" or ctx.params["compare_thesis_corridor"]
        for correction in (True, False) if both else (True,):
            cfg = CorridorConfig(corridor=name, seed=ctx.params["seed"])
            cfg.sensing = ctx.params["sensing"]
            cfg.navigation.direction_correction = correction

            def advance(f: float, base: int = done, name: str = name) -> None:
                ctx.advance((base + f) / total, f"{name} corridor")

            runs.append(run_corridor(cfg, progress=advance))
            done += 1
        metrics = write_corridor_outputs(runs, ctx.out / name)
        out.tables.append(
            metric_columns(
                f"corridor_{name}",
                f"Corridor '{name}' ({runs[0].config.sensing_label}, seed {ctx.params['seed']})",
                metrics,
            )
        )
        out.figures += [
            f"{name}/{f}" for f in CORRIDOR_FIGURES[name] if (ctx.out / name / f).is_file()
        ]
        for run_name, m in metrics.items():
            for key, value in m.items():
                out.values[f"{name}.{run_name}.{key}"] = value
    out.notes.append(
        "thesis parameters: v_c = 2.44 m/s, v_m = v_c/4, d_ls = d_s = 1.0 m; the thesis reads "
        "about 1 m/s in the narrow part off Figs 2.9 and 2.11"
    )
    return out


def servo(ctx: ItemContext) -> ItemOutput:
    """Fig 2.16 (hover from an initial image error) and Figs 2.17-2.18 (the swoop)."""
    from mavcore.servo.report import write_outputs
    from mavcore.servo.scenarios import (
        ScenarioName,
        ServoScenarioConfig,
        build_trajectory,
        run_scenario,
    )

    out = ItemOutput()
    metrics: dict[str, dict[str, Any]] = {}
    names: tuple[ScenarioName, ...] = ("hover", "swoop")
    for k, name in enumerate(names):
        tracker = ctx.params["tracker"] and name == "swoop"
        cfg = ServoScenarioConfig(tracker=tracker)
        duration = build_trajectory(name, cfg).duration + (cfg.hold if name == "swoop" else 0.0)

        def advance(t: float, k: int = k, duration: float = duration, name: str = name) -> None:
            ctx.advance((k + min(t / duration, 1.0)) / len(names), name)

        outcome = run_scenario(name, cfg, progress=advance)
        files = write_outputs(outcome, cfg, ctx.out / name)
        out.figures += [str(f.relative_to(ctx.out)) for f in files if f.suffix == ".png"]
        label = f"{name} ({'ViSP tracker' if tracker else 'geometric measurement'})"
        metrics[label] = dict(outcome.metrics)
        for key, value in outcome.metrics.items():
            out.values[f"{name}.{key}"] = value
    out.tables.append(metric_columns("servo", "IBVS scenarios (thesis 2.9-2.10)", metrics))
    out.notes.append("Fig 2.16: hover; Figs 2.17 (image features) and 2.18 (positions): swoop")
    return out


def euroc_imu(ctx: ItemContext) -> ItemOutput:
    """The IMU terms (2.11)-(2.12) of the velocity solver on the real EuRoC V1_01 IMU,
    against the ground truth (windows after 5 s)."""
    from mavcore.flow.euroc_check import imu_integration_error
    from mavcore.io.euroc import EurocSequence

    assert ctx.data is not None
    seq = EurocSequence(ctx.data / "euroc" / "V1_01_easy")
    rows = []
    cases = [(n, b) for n in ctx.params["windows"] for b in (True, False)]
    for k, (n, biases) in enumerate(cases):
        rows.append(imu_integration_error(seq, n, t_start=5.0, use_biases=biases))
        ctx.advance((k + 1) / len(cases), f"N = {n}")
    title = "EuRoC V1_01 (real IMU): (2.11)-(2.12) against the ground truth, windows after 5 s"
    return ItemOutput(
        tables=[TableData.from_dicts("euroc_imu_terms", title, rows, ".4g")],
        values={f"rmse_mm[N={r['n_samples']},{r['biases']}]": r["rmse_mm"] for r in rows},
    )
