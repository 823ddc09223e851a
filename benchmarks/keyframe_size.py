"""What a keyframe message costs today and what a compact one would (issue 13: the
uplink target is <= 100 kB/s per vehicle at 30 Hz; keyframes go as a PNG grey image
and a 16-bit PNG depth). Tracks the distributed benchmark's sequence in process,
takes every keyframe of the map with its image and depth, and measures per keyframe:

* today: the KEYFRAME message as the vehicle sends it (image PNG + depth PNG + the
  matches, search counts and pose), split into its parts;
* compact (a design, not sent by anything yet): what the server's mapper reads of the
  frame, i.e. the corners of every pyramid level (the candidates of new points and
  of the epipolar search), the depth at each corner (points from depth), a window
  of 12x12 level pixels around each corner (the 8x8 patch plus the margin its
  affine warp and gradients read, for the tracker's and the mapper's patch
  matching), the 80x60 small blurry image (relocalizer stage 1), and the same
  matches/searches/pose; all zlib-compressed. ORB descriptors (relocalizer stage 2)
  are counted apart: 32 B per corner at the levels the relocalizer describes;
* lossless alternatives for the images (bit-exact, so the server's map would not
  change): PNG at compression 9, WebP lossless, with their encoding time.

    .venv/bin/python benchmarks/keyframe_size.py [--frames 150]
"""

from __future__ import annotations

import argparse
import sys
import zlib
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

WINDOW = 12  # 8x8 patch + 2 px each side


def pyramid(image: np.ndarray, levels: int) -> list[np.ndarray]:
    import cv2

    out = [image]
    for _ in range(1, levels):
        out.append(cv2.pyrDown(out[-1]))
    return out


def windows_at(pyr: list[np.ndarray], xy0: np.ndarray, level: np.ndarray) -> np.ndarray:
    """WINDOW x WINDOW level pixels around level-0 points ``xy0`` at ``level``."""
    uv = np.round(xy0 / (2.0**level)[:, None]).astype(np.int32)
    h = WINDOW // 2
    padded = [np.pad(p, h, mode="edge") for p in pyr]
    out = np.zeros((len(uv), WINDOW, WINDOW), np.uint8)
    for i, (u, v) in enumerate(uv):
        p = padded[level[i]]
        u, v = min(max(u, 0), p.shape[1] - WINDOW), min(max(v, 0), p.shape[0] - WINDOW)
        out[i] = p[v : v + WINDOW, u : u + WINDOW]
    return out


def compact_parts(
    image: np.ndarray,
    depth: np.ndarray,
    corners: np.ndarray,
    points: np.ndarray,
    levels: int,
    factor: float,
) -> dict[str, int]:
    """Bytes of each part of the compact message of one keyframe (zlib level 6);
    ``points``: (level, u, v level-0 pixels) of the map points created from it."""
    import cv2

    pyr = pyramid(image, levels)
    level = corners[:, 2].astype(int)
    uv = np.round(corners[:, :2] / (2.0**level)[:, None]).astype(np.int32)  # level pixels
    xy0 = np.clip(np.round(corners[:, :2]).astype(int), 0, [image.shape[1] - 1, image.shape[0] - 1])
    z = depth[xy0[:, 1], xy0[:, 0]]
    units = np.round(z * factor).astype(np.uint16)
    windows = windows_at(pyr, corners[:, :2], level)
    point_windows = windows_at(pyr, points[:, 1:], points[:, 0].astype(int))
    small = cv2.GaussianBlur(cv2.resize(image, (80, 60), interpolation=cv2.INTER_AREA), (5, 5), 1.0)
    table = np.column_stack([uv.astype(np.uint16), level.astype(np.uint16)])

    def z6(a: np.ndarray) -> int:
        return len(zlib.compress(np.ascontiguousarray(a).tobytes(), 6))

    return {
        "n_corners_with_depth": int(np.sum(units > 0)),
        "corners": z6(table),
        "corner_depths": z6(units),
        "windows": z6(windows),
        "n_points": len(points),
        "windows_of_points": z6(point_windows),
        "point_table": z6(np.round(points * [1, 8, 8]).astype(np.uint16)),
        "small_image": z6(small),
        "orb_descriptors": 32 * int(np.sum(level <= 1)),
    }


def lossless_parts(image: np.ndarray, depth: np.ndarray, factor: float) -> dict[str, float]:
    """Bytes and encoding ms of bit-exact alternatives to today's PNG (level 3)."""
    import time

    import cv2

    units = np.round(depth.astype(np.float64) * factor).astype(np.uint16)
    out: dict[str, float] = {}
    for name, a, ext, params in (
        ("image_png9", image, ".png", [cv2.IMWRITE_PNG_COMPRESSION, 9]),
        ("image_webp_lossless", image, ".webp", [cv2.IMWRITE_WEBP_QUALITY, 101]),
        ("depth_png9", units, ".png", [cv2.IMWRITE_PNG_COMPRESSION, 9]),
    ):
        start = time.perf_counter()
        ok, blob = cv2.imencode(ext, a, params)
        out[name] = float(len(blob)) if ok else float("nan")
        out[name + "_ms"] = 1000.0 * (time.perf_counter() - start)
    return out


def measure(frames: int) -> tuple[list[dict[str, Any]], float]:
    from distributed_bench import sequence
    from mavcore import _core
    from mavcore.io.sequence import open_sequence
    from mavcore.net import messages as msg
    from mavcore.slam.config import SlamConfig
    from mavcore.slam.run import run_slam

    seq = open_sequence(sequence(frames))
    config = SlamConfig()
    run = run_slam(seq, config, progress=False)
    state = _core.export_map_state(run.slam._system, lambda kf: True)
    options = config.to_core().tracker.corners
    rows = []
    for kf in state["kf_id"]:
        image, depth = state[f"image_{kf}"], state[f"depth_{kf}"]
        candidate = {"image": image, "depth": depth}
        packed = msg._pack_images(candidate, ["image", "depth"], seq.camera.depth_factor)
        corners = _core.detect_corners(image, options)
        row: dict[str, Any] = {
            "keyframe": int(kf),
            "n_corners": len(corners),
            "image_png": int(packed["image.z"].size),
            "depth_png": int(packed["depth.z"].size),
        }
        mine = state["pt_source"][:, 0] == kf
        points = np.column_stack([state["pt_source"][mine, 1], state["pt_source_uv"][mine]])
        row.update(
            compact_parts(
                image, depth, corners, points, options.num_levels, seq.camera.depth_factor
            )
        )
        row.update(lossless_parts(image, depth, seq.camera.depth_factor))
        rows.append(row)
    duration = float(np.ptp(seq.timestamps))
    return rows, duration


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=150)
    args = ap.parse_args()
    rows, duration = measure(args.frames)
    n = len(rows)
    mean = {k: float(np.mean([r[k] for r in rows])) for k in rows[0] if k != "keyframe"}
    rate = n / duration
    designs = {
        "today: image PNG + 16-bit depth PNG": ["image_png", "depth_png"],
        "A: every corner (table, depth, 12x12 window) + small image": [
            "corners", "corner_depths", "windows", "small_image",
        ],
        "A + ORB descriptors (levels 0-1)": [
            "corners", "corner_depths", "windows", "small_image", "orb_descriptors",
        ],
        "B: the new points only (level, uv, depth, 12x12 window) + small image": [
            "point_table", "windows_of_points", "small_image",
        ],
        "lossless: image PNG 9 + depth PNG 9": ["image_png9", "depth_png9"],
        "lossless: image WebP + depth PNG 9": ["image_webp_lossless", "depth_png9"],
    }  # fmt: skip
    print(f"{n} keyframes in {duration:.1f} s of sequence ({rate:.2f} keyframes/s)\n")
    print("| part (mean per keyframe) | value |")
    print("|---|---|")
    for k, v in mean.items():
        print(f"| {k} | {v:.0f} |")
    # The distributed vehicles propose fewer (at most one more while one waits for
    # the server): 2.0-2.2 keyframes/s in distributed_bench on this sequence.
    remote = 2.2
    print(
        "\n| message (images / features part) | bytes per keyframe | kB/s at this rate "
        f"| kB/s at {remote} keyframes/s |"
    )
    print("|---|---|---|---|")
    for name, parts in designs.items():
        size = sum(mean[p] for p in parts) + (2 * mean["n_points"] if name[0] == "B" else 0)
        print(f"| {name} | {size:.0f} | {size * rate / 1000:.0f} | {size * remote / 1000:.0f} |")
    print("(plus matches, search counts and pose, the same in each: see distributed_bench)")


if __name__ == "__main__":
    main()
