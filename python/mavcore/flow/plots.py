"""Figures of thesis 2.1-2.3 (matplotlib, Agg backend, PNG)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mavcore.flow.corridor import CorridorRun
from mavcore.flow.velocity_scenario import CaseResult
from mavcore.report import pyplot

if TYPE_CHECKING:
    from matplotlib.figure import Figure

plt = pyplot()

_STYLES = [("tab:red", "--"), ("tab:green", ":"), ("tab:blue", "-."), ("tab:purple", "-")]


def _label(run: CorridorRun) -> str:
    dc = "with" if run.config.navigation.direction_correction else "without"
    return f"{dc} direction correction ({run.config.sensing_label})"


def plot_corridor_path(runs: Sequence[CorridorRun], path: str | Path) -> Path:
    """Figs 2.8 / 2.10: the corridor walls (NED y flipped so that left is up) and the
    flown paths."""
    corridor = runs[0].corridor
    left, right = corridor.walls()
    fig, ax = plt.subplots(figsize=(11, 4.2))
    for wall in (left, right):
        ax.plot(wall[:, 0], -wall[:, 1], color="0.3", lw=2)
    xs = np.linspace(corridor.x[0], corridor.x[-1], 200)
    ax.plot(xs, -corridor.centre_at(xs), color="0.6", lw=0.8, ls="--", label="centre line")
    for (color, ls), run in zip(_STYLES, runs):
        ax.plot(run.p[:, 0], -run.p[:, 1], color=color, ls=ls, lw=1.6, label=_label(run))
    ax.set_xlabel("x along the corridor (m)")
    ax.set_ylabel("lateral position, left up (m)")
    # Lateral scale exaggerated (about 3x) so the centring is visible.
    ax.set_ylim(
        -max(corridor.centre) - max(corridor.width), -min(corridor.centre) + max(corridor.width)
    )
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=3, fontsize=8)
    ax.set_title(f"Course in the {corridor.name} corridor")
    return _save(fig, path)


def plot_corridor_speed(runs: Sequence[CorridorRun], path: str | Path) -> Path:
    """Figs 2.9 / 2.11: speed along the path with the cruise speed v_c and the width."""
    fig, ax = plt.subplots(figsize=(11, 3.6))
    for (color, ls), run in zip(_STYLES, runs):
        ax.plot(
            run.p[:, 0], np.linalg.norm(run.v[:, :2], axis=1), color=color, ls=ls, label=_label(run)
        )
    v_c = runs[0].config.navigation.v_cruise
    ax.axhline(v_c, color="0.5", ls="--", label="$v_c$")
    ax2 = ax.twinx()
    xs = np.linspace(runs[0].corridor.x[0], runs[0].corridor.x[-1], 300)
    ax2.fill_between(xs, runs[0].corridor.width_at(xs), color="0.85", alpha=0.5, zorder=0)
    ax2.set_ylabel("free width (m)", color="0.5")
    ax2.set_ylim(0, 3 * max(runs[0].corridor.width))
    ax.set_zorder(ax2.get_zorder() + 1)
    ax.patch.set_visible(False)
    ax.set_xlabel("x along the corridor (m)")
    ax.set_ylabel("speed (m/s)")
    ax.set_ylim(0, 1.15 * v_c)
    ax.legend(loc="lower right", fontsize=8)
    return _save(fig, path)


def plot_direction_correction(runs: Sequence[CorridorRun], path: str | Path) -> Path:
    """Fig 2.12: the planned-direction offset and the raw correction (2.21) along x."""
    fig, ax = plt.subplots(figsize=(11, 3.2))
    for (color, _), run in zip(_STYLES, runs):
        if not run.config.navigation.direction_correction:
            continue
        ax.plot(
            run.frame_p[:, 0],
            np.degrees(run.delta_psi),
            color=color,
            lw=0.7,
            alpha=0.5,
            label=r"$\Delta\psi$ (2.21)",
        )
        ax.plot(
            run.frame_p[:, 0],
            np.degrees(run.psi_planned),
            color=color,
            lw=1.8,
            label="planned direction",
        )
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlabel("x along the corridor (m)")
    ax.set_ylabel("angle (deg, + = right)")
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_velocity_cases(results: Sequence[CaseResult], path: str | Path, seed: int = 0) -> Path:
    """Fig 2.5: one axis of the true velocity and of each case's estimate, and the error
    norm over time, for one trajectory."""
    fig, (ax, ax_err) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    first = next(r for r in results)
    m = first.seed == seed
    ax.plot(first.t[m], first.v_true[m, 0], color="k", ls="--", lw=2, label="true")
    for (color, _), r in zip(_STYLES, results):
        m = r.seed == seed
        ax.plot(r.t[m], r.v_est[m, 0], color=color, lw=1, label=r.label)
        err = np.linalg.norm(r.v_est[m] - r.v_true[m], axis=1)
        ax_err.semilogy(r.t[m], err, color=color, lw=1, label=r.label)
    lim = 2.5 * np.nanmax(np.abs(first.v_true[first.seed == seed, 0]))
    ax.set_ylim(-lim, lim)
    ax.set_ylabel("$v_x$ (m/s, camera frame)")
    ax.legend(fontsize=8, ncol=2)
    ax_err.set_ylabel("|error| (m/s)")
    ax_err.set_xlabel("time (s)")
    return _save(fig, path)


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
