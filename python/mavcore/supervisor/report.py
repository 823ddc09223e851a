"""Tables (markdown + CSV, thesis beside ours), metrics.yaml and path plots of the
case-study scenarios (on the shared :mod:`mavcore.report` helpers)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from mavcore.supervisor.scenarios import RunResult


def run_row(r: RunResult) -> dict[str, float]:
    """Per-run quantities in the thesis' units: T_p, T_r (total per run), T_e in s, L_p in
    m, N_r replanning episodes."""
    return {
        "T_p": float(np.sum(r.planning_ms)) / 1e3,
        "T_r": float(np.sum(r.replanning_ms)) / 1e3,
        "T_e": r.execution_time_s,
        "L_p": r.path_length_m,
        "N_r": float(r.replans),
    }


def stats(values: Sequence[float]) -> tuple[float, float, float, float]:
    v = np.asarray(values, float)
    return float(v.mean()), float(v.std()), float(v.max()), float(v.min())


def metrics(results: Sequence[RunResult], **extra) -> dict:
    """The metrics.yaml fields (times of single planning / replanning calls in ms)."""
    plans = np.concatenate([r.planning_ms for r in results] + [[]])
    replans = np.concatenate([r.replanning_ms for r in results] + [[]])

    def p95(x):
        return float(np.percentile(x, 95)) if len(x) else None

    out = {
        "runs": len(results),
        "successes": int(sum(r.success for r in results)),
        "collisions": int(sum(r.collisions for r in results)),
        "min_clearance_m": float(min(r.min_clearance_m for r in results)),
        "planning_ms_p95": p95(plans),
        "replanning_ms_p95": p95(replans),
        "replans_mean": float(np.mean([r.replans for r in results])),
        "path_length_m_mean": float(np.mean([r.path_length_m for r in results])),
        "execution_time_s_mean": float(np.mean([r.execution_time_s for r in results])),
        "brakes": int(sum(r.brakes for r in results)),
        "escapes": int(sum(r.escapes for r in results)),
    }
    out.update(extra)
    return out


def write_yaml(path: Path, data: dict) -> None:
    import yaml

    from mavcore.report import plain

    path.write_text(yaml.safe_dump(plain(data), sort_keys=False))


def write_table(out: Path, name: str, columns: list[str], rows: list[list], caption: str):
    """``name``.md and ``name``.csv (the project's :class:`~mavcore.report.TableData`);
    returns the markdown."""
    from mavcore.report import TableData, format_value

    cells = [[format_value(v, ".3f") for v in row] for row in rows]
    table = TableData(name, caption, columns, cells)
    table.write(out)
    return table.markdown()


def write_runs_csv(out: Path, results: Sequence[RunResult], labels: Sequence[str]) -> None:
    cols = [
        "run",
        "success",
        "collisions",
        "min_clearance_m",
        "T_p",
        "T_r",
        "N_r",
        "T_e",
        "L_p",
        "brakes",
        "escapes",
    ]
    lines = [",".join(cols)]
    for label, r in zip(labels, results):
        row = run_row(r)
        vals = [
            label,
            int(r.success),
            r.collisions,
            f"{r.min_clearance_m:.4f}",
            f"{row['T_p']:.5f}",
            f"{row['T_r']:.5f}",
            r.replans,
            f"{r.execution_time_s:.2f}",
            f"{r.path_length_m:.3f}",
            r.brakes,
            r.escapes,
        ]
        lines.append(",".join(str(v) for v in vals))
    (out / "runs.csv").write_text("\n".join(lines) + "\n")


def plot_paths(path: Path, result: RunResult, title: str, obstacles=None, extent=None) -> Path:
    """Top view: the first planned trajectory (green, dashed), the replanned ones (light),
    the executed track (blue); ``obstacles`` as (lo_x, lo_y, hi_x, hi_y) rectangles."""
    from matplotlib.patches import Rectangle

    from mavcore.report import pyplot

    plt = pyplot()

    fig, ax = plt.subplots(figsize=(6, 6))
    for rect in obstacles if obstacles is not None else []:
        x0, y0, x1, y1 = rect
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="0.6", alpha=0.8))
    for i, p in enumerate(result.planned):
        if i == 0:
            ax.plot(p[:, 0], p[:, 1], "g--", lw=1.5, label="first plan")
        else:
            ax.plot(
                p[:, 0],
                p[:, 1],
                color="tab:green",
                alpha=0.25,
                lw=0.8,
                label="replanned" if i == 1 else None,
            )
    if result.track is not None and len(result.track):
        ax.plot(result.track[:, 1], result.track[:, 2], "b-", lw=1.5, label="executed")
        ax.plot(*result.track[0, 1:3], "ko", label="start")
        ax.plot(*result.track[-1, 1:3], "k*", ms=10, label="end")
    if extent is not None:
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


QUANTITIES = ("T_p", "T_r", "T_e", "L_p", "N_r")
TABLE_3_5_COLUMNS = [
    "test",
    "quantity",
    "thesis mean",
    "thesis std",
    "thesis max",
    "thesis min",
    "ours mean",
    "ours std",
    "ours max",
    "ours min",
]
TABLE_3_6_COLUMNS = ["case", "quantity", "thesis mean", "thesis std", "ours mean", "ours std"]


def table_3_5_rows(test: int, results: Sequence[RunResult]) -> list[list]:
    """Table 3.5 rows of one room test: the thesis' mean, std, max, min beside ours."""
    from mavcore.supervisor.scenarios import THESIS_TABLE_3_5

    per = [run_row(r) for r in results]
    rows = []
    for q in QUANTITIES:
        theirs = THESIS_TABLE_3_5[test].get(q, (None,) * 4)
        rows.append([f"Test {test}", q, *theirs, *stats([p[q] for p in per])])
    return rows


def table_3_6_rows(case: str, results: Sequence[RunResult]) -> list[list]:
    """Table 3.6 rows of one wide-area case: the thesis' mean and std beside ours."""
    from mavcore.supervisor.scenarios import THESIS_TABLE_3_6

    per = [run_row(r) for r in results]
    rows = []
    for q in QUANTITIES:
        m, s, _, _ = stats([p[q] for p in per])
        rows.append([case, q, *THESIS_TABLE_3_6[case][q], m, s])
    return rows


def plot_room_test(path: Path, test: int, result: RunResult, seed: int) -> Path:
    """Top view of a Table 3.5 run in the 4x4 m room with its (shifted) hidden obstacle."""
    from mavcore.supervisor.scenarios import ROOM_TESTS

    (ox, oy), (sx, sy, _) = ROOM_TESTS[test]["obstacle"]
    sh = result.extra["obstacle_shift_m"]
    rect = [(ox + sh[0] - sx / 2, oy + sh[1] - sy / 2, ox + sh[0] + sx / 2, oy + sh[1] + sy / 2)]
    title = f"Test {test}: planned and executed (seed {seed})"
    return plot_paths(path, result, title, rect, (0, 4, 0, 4))


def plot_wide_area_case(path: Path, case: str, result: RunResult) -> Path:
    """Top view of a Table 3.6 run in the 100x100 m world with its boxes."""
    boxes = result.extra["boxes"]
    return plot_paths(
        path, result, f"{case}: planned and executed", boxes[:, [0, 1, 3, 4]], (0, 100, 0, 100)
    )
