"""Depth statistics of TUM-layout RGB-D folders, to compare generated Kinect depth with a real
Kinect's (the shared 7-Scenes frames).

    .venv/bin/python benchmarks/kinect_depth_stats.py SEQ [SEQ ...] [--frames 20]
    .venv/bin/python benchmarks/kinect_depth_stats.py --real --synth xyz handheld

``--real`` adds ``$MAVCORE_DATA/7scenes/redkitchen_frames_000-499``; ``--synth PRESET ...``
renders (once, cached under the mavcore cache folder) each preset's first 10 s at the default
recipe, one frame per ``10 s / --frames``. Prints markdown tables, one column per sequence:

- holes: share of pixels without a reading, overall, inside a 40-pixel margin, and the width
  of the border without depth (columns / rows where >= 90 % of the frames have none);
- quantization: the median gap between neighbouring depth levels per 0.5 m depth bin, against
  the Kinect's 1/8-pixel disparity step, z^2 * 0.125 / (580 px * 0.075 m) = z^2 * 2.87e-3 m;
- noise: the residual std of a plane fitted to 9x9 windows without holes or edges, per depth bin,
  and the correlation of horizontally and vertically neighbouring residuals (15x15 quadric fits);
  the plane's own residual, so it measures sensor noise only on flat surfaces;
- edges: along rows, depth jumps of more than 150 px per metre of baseline (f (1/z_near -
  1/z_far)), bounded by 3 valid, flat pixels on each side: the share with a hole between them
  and the hole width as a baseline (hole px / (f (1/z_near - 1/z_far))), on the left and right
  of the nearer surface.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import cv2
import numpy as np

FX = 525.0  # focal length of the colour images the depth is registered to, px
DEPTH_BINS = [(0.5, 1.0), (1.0, 1.5), (1.5, 2.0), (2.0, 2.5), (2.5, 3.0), (3.0, 3.5)]


def depth_files(folder: Path) -> list[Path]:
    lines = (folder / "depth.txt").read_text().splitlines()
    return [folder / line.split()[1] for line in lines if line.strip() and not line.startswith("#")]


def load(path: Path) -> np.ndarray:
    return cv2.imread(str(path), cv2.IMREAD_UNCHANGED).astype(np.float64) / 5000.0


def _fit_windows(d: np.ndarray, radius: int, quadric: bool, stride: int):
    """Residuals of least-squares fits in windows without holes or jumps; yields
    (mean depth, residual window)."""
    n = 2 * radius + 1
    yy, xx = np.mgrid[-radius : radius + 1, -radius : radius + 1]
    cols = [np.ones(n * n), xx.ravel(), yy.ravel()]
    if quadric:
        cols += [xx.ravel() ** 2, yy.ravel() ** 2, (xx * yy).ravel()]
    A = np.column_stack(cols)
    P = np.linalg.pinv(A)
    h, w = d.shape
    for y in range(radius, h - radius, stride):
        for x in range(radius, w - radius, stride):
            win = d[y - radius : y + radius + 1, x - radius : x + radius + 1]
            if np.any(win == 0):
                continue
            res = win.ravel() - A @ (P @ win.ravel())
            if np.abs(res).max() > 0.03 * win.mean():
                continue  # an edge or a curved object, not sensor noise
            yield float(win.mean()), res.reshape(n, n)


def measure(folder: Path, frames: int) -> dict[str, str]:
    files = depth_files(folder)
    files = files[:: max(len(files) // frames, 1)][:frames]
    stack = np.array([load(f) for f in files])
    holes = stack == 0
    out: dict[str, str] = {"frames measured": str(len(files))}
    out["hole share"] = f"{holes.mean():.3f}"
    out["hole share inside 40 px"] = f"{holes[:, 40:-40, 40:-40].mean():.3f}"
    col = holes.mean(axis=(0, 1)) >= 0.9
    row = holes.mean(axis=(0, 2)) >= 0.9

    def run(mask: np.ndarray) -> int:
        return int(np.argmax(~mask)) if not mask.all() else len(mask)

    out["border without depth L/R/T/B px"] = (
        f"{run(col)}/{run(col[::-1])}/{run(row)}/{run(row[::-1])}"
    )
    valid = stack[stack > 0]
    out["readings beyond 4 m"] = f"{(valid > 4.0).mean():.4f}"
    steps: dict[tuple, list] = {}
    plane: dict[tuple, list] = {}
    corr_h: list[float] = []
    corr_v: list[float] = []
    edges = {"right": [], "left": []}
    for d in stack:
        v = d[d > 0]
        for lo, hi in DEPTH_BINS:
            sel = v[(v >= lo) & (v < hi)]
            if len(sel) > 500:
                steps.setdefault((lo, hi), []).append(np.median(np.diff(np.unique(sel))))
        for z, res in _fit_windows(d, 4, False, 12):
            for lo, hi in DEPTH_BINS:
                if lo <= z < hi:
                    plane.setdefault((lo, hi), []).append(res.std())
        for z, res in _fit_windows(d, 7, True, 24):
            if not 1.0 <= z < 2.5 or res.var() == 0:
                continue
            corr_h.append(float((res[:, :-1] * res[:, 1:]).mean() / res.var()))
            corr_v.append(float((res[:-1] * res[1:]).mean() / res.var()))
        _edges(d, edges)
    for lo, hi in DEPTH_BINS:
        mid = 0.5 * (lo + hi)
        if (lo, hi) in steps:
            out[f"level gap {lo}-{hi} m, mm (1/8 px: {1000 * 2.87e-3 * mid**2:.1f})"] = (
                f"{1000 * np.median(steps[(lo, hi)]):.1f}"
            )
    for lo, hi in DEPTH_BINS:
        if len(plane.get((lo, hi), [])) >= 30:
            out[f"plane residual std {lo}-{hi} m, mm"] = f"{1000 * np.median(plane[(lo, hi)]):.2f}"
    if corr_h:
        out["residual correlation, lag 1 px h/v"] = (
            f"{np.median(corr_h):.2f}/{np.median(corr_v):.2f}"
        )
    for side in ("left", "right"):
        widths = np.array(edges[side])
        if len(widths):
            out[f"edges with a hole {side} of the near side"] = (
                f"{(widths > 0).mean():.2f} of {len(widths)}"
            )
            out[f"hole {side} of near, baseline-equivalent cm"] = f"{100 * np.median(widths):.1f}"
    return out


def _edges(d: np.ndarray, edges: dict[str, list]) -> None:
    h, w = d.shape
    for y in range(30, h - 30, 3):
        row = d[y]
        valid = np.flatnonzero(row > 0)
        if len(valid) < 10:
            continue
        gaps = np.diff(valid)
        za, zb = row[valid[:-1]], row[valid[1:]]
        disp = FX * np.abs(1.0 / za - 1.0 / zb)
        for i in np.flatnonzero((gaps <= 80) & (disp >= 150)):
            left_end, right_start = valid[i], valid[i + 1]
            if left_end < 3 or right_start > w - 4:
                continue
            left, right = row[left_end - 2 : left_end + 1], row[right_start : right_start + 3]
            if np.any(left == 0) or np.any(right == 0):
                continue
            if np.ptp(left) > 0.03 * left.mean() or np.ptp(right) > 0.03 * right.mean():
                continue
            a, b = left.mean(), right.mean()
            width = (gaps[i] - 1) / (FX * (1.0 / min(a, b) - 1.0 / max(a, b)))
            edges["right" if a < b else "left"].append(width)


def _synth(preset: str, frames: int) -> Path:
    from mavcore.paths import cache_dir
    from mavcore.synth import generate_sequence
    from mavcore.synth.sequence import RECIPE_FILE, SynthConfig

    # The first 10 s (300 frames at 30 Hz), sampled at the measured frames only.
    config = SynthConfig(preset=preset, n_frames=frames, fps=frames / 10.0)
    folder = cache_dir() / "synth" / f"stats-{preset}-{config.digest()}"
    if not (folder / RECIPE_FILE).is_file():
        generate_sequence(preset, folder, config=config, progress=True, overwrite=True)
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="*", type=Path, help="TUM-layout folders")
    parser.add_argument("--real", action="store_true", help="add the shared 7-Scenes frames")
    parser.add_argument("--synth", nargs="*", default=[], help="presets to render and measure")
    parser.add_argument("--frames", type=int, default=20, help="depth frames per sequence")
    args = parser.parse_args()
    folders: list[tuple[str, Path]] = [(f.name, f) for f in args.folders]
    if args.real:
        data = Path(os.environ.get("MAVCORE_DATA", Path(__file__).parents[1] / "../shared/data"))
        folders.insert(0, ("7-Scenes (real)", data / "7scenes" / "redkitchen_frames_000-499"))
    folders += [(f"synth {p}", _synth(p, args.frames)) for p in args.synth]
    if not folders:
        parser.error("give folders, --real or --synth")
    results = [(name, measure(folder, args.frames)) for name, folder in folders]
    keys: list[str] = []
    for _, r in results:
        keys += [k for k in r if k not in keys]
    print("| statistic | " + " | ".join(name for name, _ in results) + " |")
    print("|---|" + "---:|" * len(results))
    for key in keys:
        print(f"| {key} | " + " | ".join(r.get(key, "-") for _, r in results) + " |")


if __name__ == "__main__":
    main()
