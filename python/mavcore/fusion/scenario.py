"""The simulations of thesis 4.4: Monte-Carlo runs of vision-only, Pareto and SC-KF on a
3D circle under three time laws; Tables 4.1-4.4 and Figures 4.2-4.7.

Every method sees the same data and the same knowledge of the noise: the exact
acceleration-error moments evaluated at the measured attitude and specific force, the
visual variance sigma_V^2(d) of every frame and its bias E{w_V}.

SC-KF variants (both honest, both reported):

- ``sckf``: the thesis' set-up, the visual bias an augmented constant state estimated
  online from a zero-mean prior of std ``sckf_bias_prior_std``. Its default, 0.3 mm =
  |E{w_V}|, is the prior whose second moment equals the true bias squared; the result is
  sensitive to this choice, so :func:`sckf_prior_table` sweeps it (0.1-3 mm);
- ``sckf_known``: the filter is told E{w_V} (prior mean = the true bias, std 1e-5 m), the
  same knowledge the Pareto estimator uses in P1.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from mavcore.config import ConfigModel
from mavcore.fusion.models import (
    GroundTruth,
    ImuNoise,
    Measurements,
    VisionNoise,
    simulate_measurements,
)
from mavcore.fusion.montecarlo import check_recursions
from mavcore.fusion.pareto import (
    bias_and_variance,
    knee_beta_exact,
    knee_beta_grid,
    optimal_beta,
    rho_grid,
)
from mavcore.fusion.runner import Estimate, error_norms, run_pareto, run_sckf, vision_only
from mavcore.fusion.trajectories import TIME_LAWS, TimeLaw, circle_motion
from mavcore.report import TableData

FloatArray = NDArray[np.float64]
Mode = Literal["sync", "async"]

METHOD_LABELS = {
    "vision": "Vision only",
    "pareto": "Pareto (proposed)",
    "pareto_grid": "Pareto, rho grid search",
    "sckf": "SC-KF, bias estimated",
    "sckf_known": "SC-KF, bias mean known",
    "vision_debiased": "Vision minus known bias (reference)",
}
LAW_LABELS = {"trapezoidal": "Trapez. velocity", "cubic": "Cubic poly", "quintic": "5th order poly"}


class FusionScenarioConfig(ConfigModel):
    """Parameters of one fusion scenario (defaults: the thesis' synchronous case).

    The thesis gives the noise, rates, attitudes and the 30 s duration; it does not give
    the circle's size, its plane or the observed target, so radius 1.5 m, a plane tilted by
    20 deg, the target at (1.5, 3, 0) m (d from 2.8 to 5.7 m) and the bias E{w_V} on
    every axis are this implementation's choices.
    """

    mode: Mode = "sync"
    duration_s: float = Field(30.0, gt=0, description="time of one lap of the circle")
    dt_imu: float = Field(0.1, gt=0, description="IMU period T_i (s)")
    dt_vision: float = Field(0.1, gt=0, description="vision period T_V = N T_i (s)")
    sigma_acc: float = Field(0.2, ge=0, description="accelerometer noise std per body axis (m/s^2)")
    sigma_euler: tuple[float, float, float] = Field(
        (0.02, 0.03, 0.01), description="roll, pitch, yaw noise std (rad)"
    )
    euler: tuple[float, float, float] = Field(
        (0.0, np.pi / 6, 0.0), description="constant attitude (rad)"
    )
    sigma_v_min: float = Field(1e-3, ge=0, description="visual noise std at d_min (m)")
    sigma_v_max: float = Field(4e-3, ge=0, description="visual noise std at d_max (m)")
    vision_bias: float = Field(3e-4, description="visual displacement bias E{w_V}, every axis (m)")
    radius: float = Field(1.5, gt=0, description="circle radius (m)")
    tilt: float = Field(np.pi / 9, description="tilt of the circle's plane about x (rad)")
    target: tuple[float, float, float] = Field(
        (1.5, 3.0, 0.0), description="observed point, sets d (m)"
    )
    runs: int = Field(50, ge=1, description="Monte-Carlo runs per time law")
    seed: int = Field(0, ge=0)
    dropout: float = Field(
        0.0, ge=0, lt=1, description="probability of a missing visual displacement"
    )
    rho_step: float = Field(0.01, gt=0, le=1, description="T_rho of the thesis' knee search")
    sckf_bias_prior_std: float = Field(
        3e-4, gt=0, description="SC-KF bias prior std when estimated: |E{w_V}| (m)"
    )
    sckf_known_bias_std: float = Field(
        1e-5, gt=0, description="SC-KF bias prior std when known (m)"
    )
    sckf_velocity_std: float = Field(
        1e-3, gt=0, description="SC-KF initial velocity std: starts at rest (m/s)"
    )

    @classmethod
    def preset(cls, mode: Mode) -> FusionScenarioConfig:
        """The thesis' synchronous (Fig. 4.3) or asynchronous (Fig. 4.4) parameters."""
        if mode == "sync":
            return cls()
        if mode == "async":
            return cls(
                mode="async",
                dt_imu=0.01,
                sigma_acc=0.3,
                euler=(-np.pi / 4, np.pi / 8, -np.pi / 6),
                sigma_v_min=1e-4,
                sigma_v_max=4e-4,
            )
        raise ValueError(f"unknown mode {mode!r}: use 'sync' or 'async'")

    @property
    def samples_per_frame(self) -> int:
        n = self.dt_vision / self.dt_imu
        if abs(n - round(n)) > 1e-9 or round(n) < 1:
            raise ValueError(
                f"T_V = {self.dt_vision} is not a whole multiple of T_i = {self.dt_imu}"
            )
        return int(round(n))


@dataclass
class LawResult:
    """Outcome of the Monte-Carlo runs of one time law."""

    law: TimeLaw
    t_frames: FloatArray  # (M + 1,)
    truth_frames: FloatArray  # (M + 1, 3)
    mean_error: dict[str, FloatArray]  # method -> (runs,) time-averaged error norm
    error_norm: dict[str, FloatArray]  # method -> (runs, M + 1)
    first_run_positions: dict[str, FloatArray]  # method -> (M + 1, 3)
    beta: FloatArray  # (runs, M, 3) Pareto weights
    sckf_bias: FloatArray  # (runs, M, 3) SC-KF bias estimates (estimated variant)
    knee_agreement: float  # max |beta_exact - beta_grid|
    knee_example: tuple[float, float, float, float]  # (s_V, b_V, eta_a, gamma) of one step, x axis


@dataclass
class ScenarioResult:
    config: FusionScenarioConfig
    laws: list[LawResult]
    timing_ms: dict[str, dict[str, float]] = field(default_factory=dict)
    sckf_prior: TableData | None = None  # SC-KF bias-prior sensitivity


def _vision_noise(cfg: FusionScenarioConfig, path: FloatArray) -> VisionNoise:
    dist = np.linalg.norm(path - np.asarray(cfg.target), axis=1)
    return VisionNoise(
        cfg.sigma_v_min, cfg.sigma_v_max, cfg.vision_bias, float(dist.min()), float(dist.max())
    )


def simulate_law(
    cfg: FusionScenarioConfig, law: TimeLaw, runs: int, seed: int
) -> tuple[Measurements, FloatArray]:
    """Measurements of ``runs`` runs of one time law and the true positions at the frames."""
    truth = circle_motion(law, cfg.duration_s, cfg.dt_imu, cfg.radius, cfg.tilt, cfg.euler)
    N = cfg.samples_per_frame
    vis = _vision_noise(cfg, truth.position)
    imu = ImuNoise(cfg.sigma_acc, cfg.sigma_euler)
    rng = np.random.default_rng([seed, TIME_LAWS.index(law)])
    meas = simulate_measurements(truth, N, imu, vis, cfg.target, runs, rng, dropout=cfg.dropout)
    return meas, truth.position[: meas.frames * N + 1 : N]


def run_methods(cfg: FusionScenarioConfig, meas: Measurements) -> dict[str, Estimate]:
    """Every method of the comparison on the same measurements."""
    bias = np.full(3, cfg.vision_bias)
    vis = vision_only(meas)
    debiased = Estimate(
        "vision_debiased",
        vis.positions - bias * np.arange(meas.frames + 1)[None, :, None],
        vis.step_seconds,
        vis.moment_seconds,
    )
    return {
        "vision": vis,
        "pareto": run_pareto(meas),
        "pareto_grid": run_pareto(meas, knee="grid", rho_step=cfg.rho_step),
        "sckf": run_sckf(meas, 0.0, cfg.sckf_bias_prior_std, cfg.sckf_velocity_std),
        "sckf_known": run_sckf(meas, bias, cfg.sckf_known_bias_std, cfg.sckf_velocity_std),
        "vision_debiased": debiased,
    }


def measure_step_times(
    cfg: FusionScenarioConfig, repeats: int = 3, batch: int = 1
) -> dict[str, float]:
    """Median thread CPU time per vision period (ms) of each method, IMU processing of the period
    included, plus the acceleration-error moments that both methods compute. With
    ``batch`` > 1 the filters run B runs at once and the time is per run (amortised)."""
    meas, _ = simulate_law(cfg, "trapezoidal", batch, cfg.seed + 1_000)
    variants: dict[str, Callable[[], Estimate]] = {
        "pareto": lambda: run_pareto(meas),
        "pareto_grid": lambda: run_pareto(meas, knee="grid", rho_step=cfg.rho_step),
        "pareto_grid_fine": lambda: run_pareto(meas, knee="grid", rho_step=cfg.rho_step / 10),
        "sckf": lambda: run_sckf(meas, 0.0, cfg.sckf_bias_prior_std, cfg.sckf_velocity_std),
        "sckf_per_sample": lambda: run_sckf(
            meas, 0.0, cfg.sckf_bias_prior_std, cfg.sckf_velocity_std, per_sample=True
        ),
    }
    out: dict[str, float] = {}
    moments: list[float] = []
    for name, fn in variants.items():
        fn()  # warm-up
        runs = [fn() for _ in range(repeats)]
        out[name] = float(np.median([np.median(r.step_seconds) for r in runs]) * 1e3 / batch)
        moments.extend(float(np.median(r.moment_seconds)) for r in runs)
    out["moments"] = float(np.median(moments) * 1e3 / batch)
    return out


def _knee_example(meas: Measurements, pareto: Estimate) -> tuple[float, float, float, float]:
    m = meas.frames // 2
    ex = pareto.extras
    return (
        float(meas.vision_var[0, m, 0]),
        float(meas.vision_bias[0]),
        float(ex["eta_a"][0, m, 0]),
        float(ex["gamma"][0, m, 0]),
    )


def run_scenario(
    cfg: FusionScenarioConfig,
    laws: tuple[TimeLaw, ...] = TIME_LAWS,
    advance: Callable[[str], None] | None = None,
    timing: bool = True,
    prior_sweep: bool = True,
) -> ScenarioResult:
    """Monte-Carlo comparison over the time laws; ``advance(description)`` is called
    after each law (progress bars)."""
    results = []
    for law in laws:
        meas, frames = simulate_law(cfg, law, cfg.runs, cfg.seed)
        est = run_methods(cfg, meas)
        norms = {k: error_norms(e, frames) for k, e in est.items()}
        results.append(
            LawResult(
                law=law,
                t_frames=np.arange(meas.frames + 1) * cfg.dt_vision,
                truth_frames=frames,
                mean_error={k: v.mean(axis=1) for k, v in norms.items()},
                error_norm=norms,
                first_run_positions={k: e.positions[0] for k, e in est.items()},
                beta=est["pareto"].extras["beta"],
                sckf_bias=est["sckf"].extras["bias"],
                knee_agreement=float(
                    np.max(np.abs(est["pareto"].extras["beta"] - est["pareto_grid"].extras["beta"]))
                ),
                knee_example=_knee_example(meas, est["pareto"]),
            )
        )
        if advance is not None:
            advance(f"{cfg.mode} {law}")
    res = ScenarioResult(cfg, results)
    if prior_sweep:
        res.sckf_prior = sckf_prior_table(cfg)
        if advance is not None:
            advance(f"{cfg.mode} SC-KF prior")
    if timing:
        res.timing_ms = {cfg.mode: measure_step_times(cfg)}
        if advance is not None:
            advance(f"{cfg.mode} timing")
    return res


def recursion_table(
    cfg: FusionScenarioConfig, runs: int = 20_000, seconds: float = 3.0
) -> TableData:
    """Monte-Carlo check of (4.25)/(4.27) with this mode's noise on the first ``seconds``
    of the cubic-law circle: the derived recursion and the thesis' independence
    assumption (no kernel-overlap covariance)."""
    truth = circle_motion("cubic", cfg.duration_s, cfg.dt_imu, cfg.radius, cfg.tilt, cfg.euler)
    n = int(round(seconds / cfg.dt_imu)) + 1
    truth = GroundTruth(truth.t[:n], truth.position[:n], truth.acceleration[:n], truth.euler[:n])
    imu = ImuNoise(cfg.sigma_acc, cfg.sigma_euler)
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


def sckf_prior_table(
    cfg: FusionScenarioConfig,
    stds_m: tuple[float, ...] = (1e-4, 3e-4, 1e-3, 3e-3),
    law: TimeLaw = "cubic",
) -> TableData:
    """Sensitivity of the bias-estimating SC-KF to its bias prior std, next to Pareto and
    vision only on the same runs."""
    meas, frames = simulate_law(cfg, law, cfg.runs, cfg.seed)
    rows = [
        [METHOD_LABELS["vision"], _cell(error_norms(vision_only(meas), frames).mean(axis=1))],
        [METHOD_LABELS["pareto"], _cell(error_norms(run_pareto(meas), frames).mean(axis=1))],
    ]
    for sd in stds_m:
        est = run_sckf(meas, 0.0, sd, cfg.sckf_velocity_std)
        rows.append(
            [f"SC-KF, bias prior 0 ± {sd * 1e3:g} mm", _cell(error_norms(est, frames).mean(axis=1))]
        )
    title = f"SC-KF bias prior sensitivity ({cfg.mode}, {LAW_LABELS[law].lower()}, {cfg.runs} runs)"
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


# ----------------------------------------------------------------------------- tables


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
        tables.append(res.sckf_prior)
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


# ----------------------------------------------------------------------------- figures


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_paths(law: LawResult, path: Path, title: str) -> None:
    """Figs 4.3/4.4: true path, vision-only and Pareto estimates of the first run."""
    plt = _plt()
    fig = plt.figure(figsize=(6.4, 5.2))
    ax = fig.add_subplot(projection="3d")
    styles = [
        ("truth", "tab:blue", "--", "ground truth"),
        ("vision", "tab:green", "-.", "vision only"),
        ("pareto", "tab:red", "-", "Pareto"),
    ]
    for key, color, ls, label in styles:
        p = law.truth_frames if key == "truth" else law.first_run_positions[key]
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=color, ls=ls, label=label, lw=1.2)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_errors(
    law: LawResult, path: Path, title: str, methods: list[tuple[str, str, str]]
) -> None:
    """Figs 4.5-4.7: error norm over time, mean over runs (thick) and first run (thin)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.0, 3.8))
    for key, color, ls in methods:
        e = law.error_norm[key]
        ax.plot(
            law.t_frames,
            e.mean(axis=0),
            color=color,
            ls=ls,
            lw=1.8,
            label=f"{METHOD_LABELS[key]} (mean of {len(e)} runs)",
        )
        ax.plot(law.t_frames, e[0], color=color, ls=ls, lw=0.6, alpha=0.6)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("error norm [m]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_pareto_curve(
    s: float, b: float, eta_a: float, gamma: float, path: Path, rho_step: float = 0.01
) -> None:
    """Fig 4.2: the trade-off curve (P1^2, P2) over rho, with the grid and closed-form knees."""
    plt = _plt()
    rhos = np.linspace(0, 1, 2001)
    beta = optimal_beta(rhos, s, b, eta_a, gamma)
    p1, p2 = bias_and_variance(beta, s, b, eta_a, gamma)
    bg, _ = knee_beta_grid(s, b, eta_a, gamma, rho_step)
    be = knee_beta_exact(s, b, eta_a, gamma)
    fig, ax = plt.subplots(figsize=(5.4, 4.2))
    ax.plot(p1**2 * 1e6, p2 * 1e6, color="k", lw=1.2, label="beta*(rho), rho in [0, 1]")
    g1, g2 = bias_and_variance(
        optimal_beta(rho_grid(rho_step), s, b, eta_a, gamma), s, b, eta_a, gamma
    )
    ax.plot(g1**2 * 1e6, g2 * 1e6, ".", ms=3, color="0.5", label=f"grid T_rho = {rho_step}")
    for beta_k, mk, lab in [(bg, "s", "knee, rho search"), (be, "*", "knee, closed form")]:
        q1, q2 = bias_and_variance(beta_k, s, b, eta_a, gamma)
        ax.plot(
            q1**2 * 1e6, q2 * 1e6, mk, ms=9, mfc="none", label=f"{lab} (beta = {float(beta_k):.3f})"
        )
    lim = max(float(np.max(p1**2)), float(np.max(p2))) * 1e6
    ax.plot([0, lim], [0, lim], ":", color="tab:blue", lw=0.8, label="P2 = P1^2")
    ax.set_xlabel("P1^2 [mm^2]")
    ax.set_ylabel("P2 [mm^2]")
    ax.set_title("Pareto trade-off of one fusion step")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def scenario_figures(res: ScenarioResult, out_dir: Path) -> list[Path]:
    """Write this mode's figures (first time law for the single-law figures)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    law = res.laws[0]
    label = LAW_LABELS[law.law].lower()
    paths = [out_dir / f"fig4_2_pareto_curve_{res.config.mode}.png"]
    plot_pareto_curve(*law.knee_example, paths[0], res.config.rho_step)
    mode = res.config.mode
    name = "Synchronous" if mode == "sync" else "Asynchronous"
    # thesis figure numbers: paths 4.3 / 4.4, error norms 4.5 / 4.6, SC-KF comparison 4.7 (async)
    names = ("fig4_3", "fig4_5", "fig") if mode == "sync" else ("fig4_4", "fig4_6", "fig4_7")
    p = out_dir / f"{names[0]}_{mode}_paths.png"
    plot_paths(law, p, f"{name} case, {label} law")
    paths.append(p)
    p = out_dir / f"{names[1]}_{mode}_error.png"
    plot_errors(
        law,
        p,
        f"{name} case: error norm ({label})",
        [("vision", "tab:blue", "--"), ("pareto", "tab:red", "-")],
    )
    paths.append(p)
    p = out_dir / f"{names[2]}_{mode}_sckf.png"
    methods = [("sckf", "k", "-."), ("sckf_known", "0.5", ":"), ("pareto", "tab:red", "-")]
    plot_errors(law, p, f"{name} case: SC-KF and Pareto ({label})", methods)
    paths.append(p)
    return paths


def write_outputs(res: ScenarioResult, out_dir: Path) -> tuple[list[TableData], list[Path]]:
    """Tables (md + csv), figures (png) and the configuration (yaml) into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    res.config.to_yaml(out_dir / f"config_{res.config.mode}.yaml")
    tables = scenario_tables(res)
    for t in tables:
        t.write(out_dir)
    return tables, scenario_figures(res, out_dir)
