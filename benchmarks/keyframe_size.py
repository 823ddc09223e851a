"""What a keyframe message costs in each codec of mavcore.net.messages (issue 13: the
uplink target is <= 100 kB/s per vehicle at 30 Hz). Tracks the distributed
benchmark's sequence in process, takes every keyframe of the map with its image and
depth, and measures per keyframe:

* lossless (``--keyframe-codec lossless``): PNG grey image + 16-bit PNG depth, as
  ``encode_keyframe`` sends them;
* compact (the default codec, as ``encode_keyframe`` sends it): the WebP image at
  COMPACT_IMAGE_QUALITY and the sparse depth (zlib of the units kept at the corners'
  3x3 neighbourhoods and the (3.12) subsampling pixels), the encoding CPU time, and
  what the loss does to what the server reads: grey-level error, the corners of the
  decoded image against the original's (same position at the same level), and the
  zero-mean SSD per pixel of the 8x8 patches at the original corners between the
  decoded and the original image (the tracker accepts a match under
  ``max_zmssd_per_pixel``); the same for other WebP qualities (``--qualities``);
* patch designs (measured earlier, not built): what the server's mapper reads of the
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


def corner_match(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of corners ``a`` (x, y, level) with a corner of ``b`` at the same level
    within 0.5 level-0 pixels."""
    if not len(a):
        return 1.0
    keys = {(int(c[2]), int(round(2 * c[0])), int(round(2 * c[1]))) for c in b}
    hits = 0
    for x, y, lv in a[:, :3]:
        near = [(int(lv), int(round(2 * x)) + i, int(round(2 * y)) + j) for i in (-1, 0, 1)
                for j in (-1, 0, 1)]  # fmt: skip
        hits += any(k in keys for k in near)
    return hits / len(a)


def patch_zmssd(original: np.ndarray, decoded: np.ndarray, corners: np.ndarray) -> float:
    """Median zero-mean SSD per pixel between the 8x8 level-0 patches of the two images
    at the level-0 corners (as the tracker scores a match)."""
    values = []
    h, w = original.shape
    for x, y in np.round(corners[corners[:, 2] == 0, :2]).astype(int):
        if 4 <= x < w - 4 and 4 <= y < h - 4:
            p = original[y - 4 : y + 4, x - 4 : x + 4].astype(np.float64)
            q = decoded[y - 4 : y + 4, x - 4 : x + 4].astype(np.float64)
            d = (p - p.mean()) - (q - q.mean())
            values.append(float(np.mean(d * d)))
    return float(np.median(values)) if values else float("nan")


def planner_points(full: np.ndarray, sparse: np.ndarray, camera: np.ndarray) -> dict[str, float]:
    """The (3.12) samples the server's planner maps take of the compact keyframe's
    sparse depth against those of the full depth: counts, and the share of the full
    ones found at the same pixel with the same depth."""
    from mavcore.camera import PinholeCamera
    from mavcore.mapping.cloud import depth_to_cloud

    fx, fy, cx, cy, w, h = (float(c) for c in camera)
    cam = PinholeCamera(fx, fy, cx, cy, int(w), int(h))
    a = depth_to_cloud(full, cam, np.eye(4)).points
    b = depth_to_cloud(sparse, cam, np.eye(4)).points
    same = {tuple(p) for p in np.asarray(b).tolist()}
    found = sum(tuple(p) in same for p in np.asarray(a).tolist())
    return {"planner_points_full": len(a), "planner_points_compact": len(b),
            "planner_points_same": found / max(1, len(a))}  # fmt: skip


def codec_parts(
    candidate: dict[str, Any], factor: float, options: Any, qualities: list[int]
) -> dict[str, float]:
    """Sizes (bytes), CPU ms and effects of both codecs on one keyframe."""
    import time

    import cv2
    from mavcore import _core
    from mavcore.net import messages as msg

    out: dict[str, float] = {}
    for codec in msg.KEYFRAME_CODECS:
        start = time.process_time()
        payload = msg.encode_keyframe("uav1", 1, candidate, factor, codec=codec,
                                      corner_options=options)  # fmt: skip
        out[f"{codec}_encode_cpu_ms"] = 1000.0 * (time.process_time() - start)
        meta, fields = msg.decode_keyframe(payload)
        out[f"{codec}_image"] = meta["packed"]["image"][1].size
        out[f"{codec}_depth"] = meta["packed"]["depth"][1].size
        if codec == "compact":
            out["compact_depth_kept"] = float(np.mean(fields["depth"] > 0))
            out.update(planner_points(candidate["depth"], fields["depth"], candidate["camera"]))
    image = candidate["image"]
    corners = np.asarray(_core.detect_corners(image, options))
    for q in qualities:
        blob = msg._webp(image, q)
        decoded = cv2.imdecode(blob, cv2.IMREAD_GRAYSCALE)
        mine = np.asarray(_core.detect_corners(decoded, options))
        diff = np.abs(decoded.astype(int) - image)
        out[f"webp{q}_bytes"] = blob.size
        out[f"webp{q}_error_mean"] = float(diff.mean())
        out[f"webp{q}_corners_kept"] = corner_match(corners, mine)
        out[f"webp{q}_corners_new"] = 1.0 - corner_match(mine, corners)
        out[f"webp{q}_patch_zmssd_px"] = patch_zmssd(image, decoded, corners)
    return out


def measure(frames: int, qualities: list[int]) -> tuple[list[dict[str, Any]], float]:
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
        i = int(np.flatnonzero(state["kf_id"] == kf)[0])
        candidate = {"image": image, "depth": depth, "camera": state["kf_camera"][i]}
        row.update(codec_parts(candidate, seq.camera.depth_factor, options, qualities))
        rows.append(row)
    duration = float(np.ptp(seq.timestamps))
    return rows, duration


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--qualities", type=int, nargs="*", default=[75, 85, 90, 95])
    args = ap.parse_args()
    rows, duration = measure(args.frames, args.qualities)
    n = len(rows)
    mean = {k: float(np.mean([r[k] for r in rows])) for k in rows[0] if k != "keyframe"}
    rate = n / duration
    designs = {
        "built, lossless codec: image PNG + 16-bit depth PNG": ["lossless_image", "lossless_depth"],
        "built, compact codec: image WebP + sparse depth": ["compact_image", "compact_depth"],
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
        if not k.startswith("webp"):
            print(f"| {k} | {v:.4g} |")
    from mavcore.slam.config import SlamConfig

    limit = SlamConfig().tracker.max_zmssd_per_pixel
    print(
        "\n| WebP quality | image bytes | mean grey error | corners kept | corners new "
        f"| median patch ZMSSD / px (tracker accepts < {limit:g}) |"
    )
    print("|---|---|---|---|---|---|")
    for q in args.qualities:
        m = {k: mean[f"webp{q}_{k}"] for k in
             ("bytes", "error_mean", "corners_kept", "corners_new", "patch_zmssd_px")}  # fmt: skip
        print(
            f"| {q} | {m['bytes']:.0f} | {m['error_mean']:.2f} | {m['corners_kept']:.3f} "
            f"| {m['corners_new']:.3f} | {m['patch_zmssd_px']:.1f} |"
        )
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
    print("(plus matches, search counts and pose, zipped in the compact codec: distributed_bench)")


if __name__ == "__main__":
    main()
