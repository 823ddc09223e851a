"""Chapter 4 items: Tables 4.1-4.4 and Figs 4.3-4.7 (Pareto fusion against SC-KF, the
synchronous and the asynchronous case) and the same estimators on the real EuRoC IMU.
Each function calls :mod:`mavcore.fusion`'s own scenario and report writers."""

from __future__ import annotations

from mavcore.reproduce.registry import ItemContext, ItemOutput


def fusion(ctx: ItemContext) -> ItemOutput:
    """One case (``mode`` sync or async) of thesis 4.4 over the three time laws."""
    from mavcore.fusion.report import write_outputs
    from mavcore.fusion.scenario import FusionScenarioConfig, run_scenario

    mode = ctx.params["mode"]
    cfg = FusionScenarioConfig.preset(mode).model_copy(update={"runs": ctx.params["runs"]})
    steps = [0]
    total = 3 + int(ctx.params["prior_sweep"]) + 1  # the laws, the SC-KF prior sweep, timing

    def advance(description: str) -> None:
        steps[0] += 1
        ctx.advance(steps[0] / total, description)

    res = run_scenario(cfg, advance=advance, timing=True, prior_sweep=ctx.params["prior_sweep"])
    tables, figures = write_outputs(res, ctx.out)
    out = ItemOutput(tables=tables, figures=[p.name for p in figures if p.is_file()])
    for law in res.laws:
        for method, errors in law.mean_error.items():
            out.values[f"{law.law}.{method}"] = float(errors.mean())
    for method, ms in res.timing_ms.get(mode, {}).items():
        out.values[f"ms.{method}"] = ms
    out.notes.append(f"{cfg.runs} Monte-Carlo runs per time law, seed {cfg.seed}")
    return out


def fusion_euroc(ctx: ItemContext) -> ItemOutput:
    """Pareto fusion and SC-KF on the real 200 Hz EuRoC V1_01 IMU, the visual
    displacements simulated from the ground truth with the thesis' noise model."""
    from mavcore.fusion.realimu import RealImuConfig, plot_real_imu, real_imu_table, run_real_imu

    assert ctx.data is not None
    sequence = ctx.data / "euroc" / "V1_01_easy"
    results = []
    biases = ctx.params["biases_mm"]
    for k, b in enumerate(biases):
        ctx.advance(k / len(biases), f"b_V = {b:+.2f} mm")
        cfg = RealImuConfig(runs=ctx.params["runs"], vision_bias=b * 1e-3, seed=0)
        results.append(run_real_imu(sequence, cfg))
    figures = plot_real_imu(results[0], ctx.out)
    out = ItemOutput(tables=[real_imu_table(results)], figures=[p.name for p in figures])
    for res in results:
        tag = f"{res.config.vision_bias * 1e3:+.2f}mm"
        for method, e in res.error_norm.items():
            out.values[f"{tag}.{method}"] = float(e.mean())
    out.notes.append("real IMU (145 s, 200 Hz); vision displacements simulated at 20 Hz")
    return out
