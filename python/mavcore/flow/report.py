"""Reports of the flow-navigation scenarios: the corridor's metrics, per-run CSVs and
figures (``mavcore scenario corridor``, ``benchmarks/flow_bench.py``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from mavcore.flow.corridor import CorridorRun
from mavcore.flow.plots import (
    plot_corridor_path,
    plot_corridor_speed,
    plot_direction_correction,
)


def write_corridor_outputs(runs: list[CorridorRun], out: Path) -> dict:
    """metrics.yaml, one CSV per run and the PNG figures of thesis 2.3."""
    out.mkdir(parents=True, exist_ok=True)
    metrics = {}
    for run in runs:
        name = (
            "with_correction"
            if run.config.navigation.direction_correction
            else "without_correction"
        )
        metrics[name] = run.metrics
        table = np.column_stack([run.t, run.p, run.v])
        np.savetxt(
            out / f"{name}_state.csv",
            table,
            delimiter=",",
            fmt="%.6f",
            header="t,x,y,z,vx,vy,vz (true, world frame: x along, y right, z down)",
        )
        frames = np.column_stack(
            [
                run.frame_t,
                run.frame_p[:, :2],
                run.v_true,
                run.v_est,
                run.d_left,
                run.d_right,
                run.e_lateral,
                run.delta_psi,
                run.psi_planned,
                run.f_cruise,
                run.f_lateral,
            ]
        )
        np.savetxt(
            out / f"{name}_frames.csv",
            frames,
            delimiter=",",
            fmt="%.6f",
            header="t,x,y,v_true_x,v_true_y,v_true_z,v_est_x,v_est_y,v_est_z,d_left,d_right,"
            "e_lateral,delta_psi,psi_planned,f_cruise,f_lateral (body frame velocities)",
        )
    (out / "metrics.yaml").write_text(yaml.safe_dump(metrics, sort_keys=False))
    runs[0].config.to_yaml(out / "config.yaml")
    plot_corridor_path(runs, out / "path.png")
    plot_corridor_speed(runs, out / "speed.png")
    if any(r.config.navigation.direction_correction for r in runs):
        plot_direction_correction(runs, out / "direction_correction.png")
    return metrics
