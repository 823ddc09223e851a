"""Reports of the IBVS grasping scenarios: the files of ``mavcore scenario swoop|hover|
moving-target`` (config, metrics, stability conditions, the log and the figures)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from mavcore.report import pyplot
from mavcore.servo.camera_sim import plot_tracked_frames
from mavcore.servo.scenarios import ScenarioOutcome, ServoScenarioConfig


def write_outputs(outcome: ScenarioOutcome, cfg: ServoScenarioConfig, out: Path) -> list[Path]:
    """config.yaml, metrics.yaml, stability.txt, log.npz and the PNG plots."""
    out.mkdir(parents=True, exist_ok=True)
    cfg.to_yaml(out / "config.yaml")
    (out / "metrics.yaml").write_text(
        yaml.safe_dump(
            {
                k: (float(v) if isinstance(v, (float, np.floating)) else v)
                for k, v in outcome.metrics.items()
            },
            sort_keys=False,
        )
    )
    (out / "stability.txt").write_text(str(outcome.stability) + "\n")
    res = outcome.result
    np.savez(
        out / "log.npz", **{k: getattr(res, k) for k in res.__dataclass_fields__ if k != "failed"}
    )
    files = [
        out / "config.yaml",
        out / "metrics.yaml",
        out / "stability.txt",
        out / "log.npz",
        *plot_outcome(outcome, out),
    ]
    if outcome.tracker_log:
        if plot_tracked_frames(outcome.tracker_log, out / "tracked_frames.png"):
            files.append(out / "tracked_frames.png")
    return files


def plot_outcome(outcome: ScenarioOutcome, out: Path) -> list[Path]:
    plt = pyplot()

    res = outcome.result
    t = res.t
    paths = []
    # Fig 2.16 / 2.17: features against the plan, errors and error rates.
    fig, ax = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for i, c in enumerate(("tab:blue", "tab:red")):
        ax[0].plot(t, res.v[:, i], c, label=f"$v_{i + 1}$")
        ax[0].plot(t, res.v_d[:, i], c, ls="--", label=f"$v_{{{i + 1},d}}$")
        ax[1].plot(t, res.v[:, i] - res.v_d[:, i], c, label=f"$e_{{v,{i + 1}}}$")
        ax[1].plot(
            t, res.v_dot[:, i] - res.v_dot_d[:, i], c, ls=":", label=rf"$\dot e_{{v,{i + 1}}}$"
        )
    ax[0].set_ylabel("virtual image coordinate")
    ax[1].set_ylabel("error, error rate [1/s]")
    ax[1].set_xlabel("t [s]")
    ax[0].legend(ncol=4, fontsize=8)
    ax[1].legend(ncol=4, fontsize=8)
    ax[0].set_title(
        f"{outcome.name}: image features" + ("" if res.converged else f" (FAILED: {res.failed})")
    )
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(out / "image_features.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    # Fig 2.18: positions, vision estimate through Γ^-1 against truth.
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for i, lbl in enumerate(("x", "z")):
        ax[i].plot(t, res.r[:, i], "k", label=f"${lbl}_q$ (truth)")
        ax[i].plot(
            t, res.r_vision[:, i], "tab:orange", label=f"${lbl}_v$ (vision, $\\Gamma^{{-1}}$)"
        )
        ax[i].plot(t, res.r_d[:, i], "tab:green", ls="--", label=f"${lbl}_d$ (plan)")
        ax[i].set_ylabel(f"{lbl} rel. to cylinder [m]")
        ax[i].legend(fontsize=8)
        ax[i].grid(alpha=0.3)
    ax[2].plot(t, np.degrees(res.theta), "k", label=r"$\theta$")
    ax[2].plot(t, np.degrees(res.theta_c), "tab:purple", ls="--", label=r"$\theta_c$")
    if outcome.name == "moving-target":
        ax[0].plot(t, res.r_world[:, 0], "tab:gray", lw=0.8, label="$x$ world")
        ax[0].plot(t, [outcome.target(tt)[0][0] for tt in t], "tab:cyan", lw=0.8, label="target x")
        ax[0].legend(fontsize=8)
    ax[2].set_ylabel("pitch [deg]")
    ax[2].set_xlabel("t [s]")
    ax[2].legend(fontsize=8)
    ax[2].grid(alpha=0.3)
    fig.tight_layout()
    paths.append(out / "positions.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths
