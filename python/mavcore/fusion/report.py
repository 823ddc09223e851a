"""Reports of the thesis 4.4 simulations: Tables 4.1-4.4 and the checks next to them
(knee, SC-KF prior sensitivity, bias/variance recursions) as markdown + CSV, and
:func:`write_outputs` for ``mavcore scenario fusion``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mavcore.fusion.models import GroundTruth, ImuNoise
from mavcore.fusion.montecarlo import check_recursions
from mavcore.fusion.plots import scenario_figures
from mavcore.fusion.scenario import (
    LAW_LABELS,
    METHOD_LABELS,
    SCKF_PRIOR_LAW,
    FusionScenarioConfig,
    ScenarioResult,
    _vision_noise,
)
from mavcore.fusion.trajectories import circle_motion
from mavcore.report import TableData

FloatArray = NDArray[np.float64]


def recursion_table(
    cfg: FusionScenarioConfig, runs: int = 20_000, seconds: float = 3.0
) -> TableData:
    """Monte-Carlo check of (4.25)/(4.27) with this mode's noise on the first ``seconds``
    of the cubic-law circle: the derived recursion and the thesis' independence
    assumption (no kernel-overlap covariance)."""
    truth = circle_motion("cubic", cfg.duration_s, cfg.dt_imu, cfg.radius, cfg.tilt, cfg.euler)
    n = int(round(seconds / cfg.dt_imu)) + 1
    truth = GroundTruth(truth.t[:n], truth.position[:n], truth.acceleration[:n], truth.euler[:n])
    imu = ImuNoise(np.asarray(cfg.sigma_acc, dtype=float), np.asarray(cfg.sigma_euler, dtype=float))
    vis = _vision_noise(cfg, truth.position)
    rows = []
    for overlap, label in (
        (True, "derived (with kernel overlap)"),
        (False, "thesis independence assumption"),
    ):
        chk = check_recursions(
            truth,
            cfg.samples_per_frame,
            imu,
            vis,
            cfg.target,
            runs,
            cfg.seed,
            overlap_covariance=overlap,
        )
        z = chk.mean_gap / chk.mean_sampling_error
        rows.append(
            [
                label,
                f"{100 * np.max(np.abs(chk.variance_ratio - 1)):.2f} %",
                f"{100 * np.max(chk.mean_gap):.2f} %",
                f"{np.max(z):.2f}",
                f"{np.mean(chk.beta[1:]):.3f}",
            ]
        )
    mean_std = 100 * np.max(chk.mean_sampling_error)
    header = [
        "P1, P2 recursion",
        f"max |var / P2 - 1| (sampling std {100 * np.sqrt(2 / runs):.1f} %)",
        f"max |mean - P1| / |P1| (sampling std up to {mean_std:.1f} %)",
        "max |mean - P1| / sampling std",
        "mean beta",
    ]
    title = (
        f"Bias/variance recursions against {runs} Monte-Carlo runs ({cfg.mode}, N = "
        f"{cfg.samples_per_frame}, {len(chk.p1)} fused displacements x 3 axes)"
    )
    return TableData(f"table_recursions_{cfg.mode}", title, header, rows)


def sckf_prior_table(cfg: FusionScenarioConfig, errors: dict[str, FloatArray]) -> TableData:
    """The SC-KF bias-prior sensitivity (:func:`sckf_prior_errors`) as a table."""
    rows = [[label, _cell(e)] for label, e in errors.items()]
    law = LAW_LABELS[SCKF_PRIOR_LAW].lower()
    title = f"SC-KF bias prior sensitivity ({cfg.mode}, {law}, {cfg.runs} runs)"
    return TableData(
        f"table_sckf_prior_{cfg.mode}", title, ["Method", "average error norm [m]"], rows
    )


def knee_table(res: ScenarioResult) -> TableData:
    """Closed-form knee against the thesis' rho search: beta gap and effect on the error."""
    header = ["Case"] + [LAW_LABELS[r.law] for r in res.laws]
    rows = [
        [f"max |beta_exact - beta_grid| (T_rho = {res.config.rho_step})"]
        + [f"{r.knee_agreement:.2e}" for r in res.laws],
        [f"{METHOD_LABELS['pareto']} [m]"] + [_cell(r.mean_error["pareto"]) for r in res.laws],
        [f"{METHOD_LABELS['pareto_grid']} [m]"]
        + [_cell(r.mean_error["pareto_grid"]) for r in res.laws],
    ]
    return TableData(
        f"table_knee_{res.config.mode}",
        f"Knee point: closed form against rho search ({res.config.mode})",
        header,
        rows,
    )


def _cell(values: FloatArray) -> str:
    return f"{values.mean():.4f} ± {values.std():.4f}"


def error_table(res: ScenarioResult, name: str, title: str, methods: list[str]) -> TableData:
    """Mean ± std over runs of the time-averaged error norm (m), one column per law."""
    header = ["Case"] + [LAW_LABELS[r.law] for r in res.laws]
    rows = [
        [f"{METHOD_LABELS[m]} [m]"] + [_cell(r.mean_error[m]) for r in res.laws] for m in methods
    ]
    return TableData(name, title, header, rows)


def improvement_row(res: ScenarioResult, better: str, worse: str) -> list[str]:
    """Relative error reduction of ``better`` over ``worse`` (mean over runs), per law."""
    cells = []
    for r in res.laws:
        a, b = r.mean_error[better].mean(), r.mean_error[worse].mean()
        cells.append(f"{100 * (b - a) / b:+.1f} %")
    return [f"{METHOD_LABELS[better]} vs {METHOD_LABELS[worse]}"] + cells


def scenario_tables(res: ScenarioResult) -> list[TableData]:
    """Table 4.1 (sync) or 4.2 + 4.3 (async) and this mode's Table 4.4 column."""
    runs = res.config.runs
    prior = f"SC-KF bias prior 0 ± {res.config.sckf_bias_prior_std * 1e3:g} mm"
    tables = []
    all_methods = ["vision", "pareto", "sckf", "sckf_known", "vision_debiased"]
    if res.config.mode == "sync":
        t = error_table(
            res,
            "table4_1",
            f"Table 4.1: average error norm, synchronous case ({runs} runs, mean ± std; {prior})",
            all_methods,
        )
        t.rows.append(improvement_row(res, "pareto", "vision"))
        tables.append(t)
    else:
        t = error_table(
            res,
            "table4_2",
            f"Table 4.2: average error norm, asynchronous case ({runs} runs, mean ± std)",
            ["vision", "pareto"],
        )
        t.rows.append(improvement_row(res, "pareto", "vision"))
        tables.append(t)
        t3 = error_table(
            res,
            "table4_3",
            f"Table 4.3: Pareto against SC-KF, asynchronous case ({runs} runs; {prior})",
            ["pareto", "sckf", "sckf_known", "vision_debiased"],
        )
        t3.rows.append(improvement_row(res, "pareto", "sckf"))
        t3.rows.append(improvement_row(res, "pareto", "sckf_known"))
        tables.append(t3)
    tables.append(knee_table(res))
    if res.sckf_prior is not None:
        tables.append(sckf_prior_table(res.config, res.sckf_prior))
    if res.timing_ms:
        tables.append(timing_table(res.timing_ms, f"table4_4_{res.config.mode}"))
    return tables


TIMING_LABELS = {
    "pareto": "Pareto, closed-form knee",
    "pareto_grid": "Pareto, rho search T_rho = 0.01 (thesis)",
    "pareto_grid_fine": "Pareto, rho search T_rho = 0.001",
    "sckf": "SC-KF (one propagation per period)",
    "sckf_per_sample": "SC-KF (propagation per IMU sample)",
    "moments": "of which: gravity-compensated acceleration and its error moments (both)",
}


def timing_table(timing_ms: dict[str, dict[str, float]], name: str = "table4_4") -> TableData:
    """Table 4.4: median time per vision period (ms), one column per mode."""
    modes = list(timing_ms)
    header = ["Method [ms per vision period]"] + [f"{m} (this machine)" for m in modes]
    rows = [
        [label] + [f"{timing_ms[m][k]:.3f}" for m in modes] for k, label in TIMING_LABELS.items()
    ]
    return TableData(
        name, "Table 4.4: computational time per step (single run, Python/numpy)", header, rows
    )


def write_outputs(res: ScenarioResult, out_dir: Path) -> tuple[list[TableData], list[Path]]:
    """Tables (md + csv), figures (png) and the configuration (yaml) into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    res.config.to_yaml(out_dir / f"config_{res.config.mode}.yaml")
    tables = scenario_tables(res)
    for t in tables:
        t.write(out_dir)
    return tables, scenario_figures(res, out_dir)
