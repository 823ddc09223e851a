"""Figures 4.2-4.7 of the thesis 4.4 simulations (matplotlib, Agg, PNG)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mavcore.fusion.pareto import (
    bias_and_variance,
    knee_beta_exact,
    knee_beta_grid,
    optimal_beta,
    rho_grid,
)
from mavcore.fusion.scenario import LAW_LABELS, METHOD_LABELS, LawResult, ScenarioResult
from mavcore.report import pyplot


def plot_paths(law: LawResult, path: Path, title: str) -> None:
    """Figs 4.3/4.4: true path, vision-only and Pareto estimates of the first run."""
    plt = pyplot()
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
    plt = pyplot()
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
    plt = pyplot()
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
