"""Repeated SLAM runs: does any run publish a wrong pose as OK?

The mapper thread's timing differs from run to run (more so on a busy machine), so a
single benchmark pass can miss a failure that shows once in ten runs. This script runs
each (preset, mode) pair ``--runs`` times, optionally with ``--load N`` busy processes
competing for the cores, and prints per pair: the ATE (RMSE over the frames published
OK, SE(3)-aligned), the worst single-frame error among them, and the LOST frames.
A wrong pose published as OK shows up as a large worst-frame error.

    .venv/bin/python benchmarks/slam_stress.py [--runs 10] [--load 2] [--frames 200]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time
from pathlib import Path

import numpy as np

PAIRS = (
    ("floor", "rgbd"),
    ("mav", "rgbd"),
    ("xyz", "rgbd"),
    ("floor", "depth-every-frame"),
    ("mav", "depth-every-frame"),
    ("floor", "depth-first-frame"),
    ("mav", "depth-first-frame"),
)


def _busy(seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pass


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--runs", type=int, default=10, help="runs per (preset, mode)")
    parser.add_argument("--frames", type=int, default=200, help="frames per generated sequence")
    parser.add_argument("--load", type=int, default=0, help="busy processes running alongside")
    parser.add_argument("--out", type=Path, help="also write the table (markdown) here")
    args = parser.parse_args()

    from mavcore.eval import ate
    from mavcore.io.sequence import open_sequence
    from mavcore.report import TableData, progress_bar
    from mavcore.slam import SlamConfig
    from mavcore.slam.run import run_slam
    from slam_tables import generated, report

    rows = []
    busy: list[mp.Process] = []
    try:
        with progress_bar() as progress:
            task = progress.add_task("SLAM runs", total=len(PAIRS) * args.runs)
            for preset, mode in PAIRS:
                seq = open_sequence(generated(preset, True, args.frames))
                ates, worst, lost = [], [], []
                for _ in range(args.runs):
                    progress.update(task, description=f"{preset} [{mode}]")
                    busy = [mp.Process(target=_busy, args=(3600.0,)) for _ in range(args.load)]
                    for p in busy:
                        p.start()
                    run = run_slam(seq, SlamConfig(mode=mode), progress=False)
                    for p in busy:
                        p.terminate()
                    result = ate(seq.groundtruth, run.trajectory, align="se3")
                    ates.append(result.rmse)
                    worst.append(result.max)
                    lost.append(run.count("lost"))
                    progress.advance(task)
                rows.append((preset, mode, ates, worst, lost))
    finally:
        for p in busy:
            p.terminate()

    header = ["preset", "mode", "ATE median", "ATE worst run", "worst single frame"]
    header += ["runs with LOST frames", "LOST frames (max per run)"]
    cells = [
        [preset, mode, f"{1e3 * np.median(ates):.1f}", f"{1e3 * max(ates):.1f}"]
        + [f"{1e3 * max(worst):.1f}", str(sum(n > 0 for n in lost)), str(max(lost))]
        for preset, mode, ates, worst, lost in rows
    ]
    lines = [
        "",
        f"{args.runs} runs per row, {args.load} busy processes alongside; errors in mm",
        "",
        TableData("slam_stress", "", header, cells).markdown(title=False).rstrip(),
    ]
    report(lines, args.out)


if __name__ == "__main__":
    main()
