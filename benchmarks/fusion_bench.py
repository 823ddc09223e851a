"""Fusion benchmark (issue 7, thesis Table 4.4): time per step of Pareto fusion and SC-KF.

    .venv/bin/python benchmarks/fusion_bench.py [--repeats 5] [--batch 50] [--out DIR]

A "step" is one vision period: the period's IMU samples (1 in the synchronous case, 10
in the asynchronous one) and one visual displacement. Both methods compute the same
acceleration-error moments inside the step; that share is listed on its own line.
Column "single run": one filter (B = 1), the thesis' setting; in Python/numpy it is
dominated by per-call overhead. Column "per run of B": B filters advanced together,
time divided by B, i.e. the arithmetic cost. Medians over the 300 steps of a 30 s run,
then over ``--repeats`` runs, on this (shared) machine; CPU time of the calling thread,
which other processes' load does not inflate.
"""

from __future__ import annotations

import argparse
import platform
from pathlib import Path

from mavcore.fusion.report import TIMING_LABELS
from mavcore.fusion.scenario import FusionScenarioConfig, measure_step_times
from mavcore.report import TableData
from rich.console import Console
from rich.progress import track


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per method (median)")
    parser.add_argument("--batch", type=int, default=50, help="B of the amortised column")
    parser.add_argument("--out", type=Path, default=None, help="write table4_4_bench.md/.csv here")
    args = parser.parse_args()
    cases = [(mode, b) for mode in ("sync", "async") for b in (1, args.batch)]
    times: dict[tuple[str, int], dict[str, float]] = {}
    for mode, b in track(cases, description="timing"):
        times[(mode, b)] = measure_step_times(
            FusionScenarioConfig.preset(mode), args.repeats, batch=b
        )  # type: ignore[arg-type]
    header = ["Method [ms per step]"] + [
        f"{mode}, {'single run' if b == 1 else f'per run of {b}'}" for mode, b in cases
    ]
    rows = [
        [label] + [f"{times[c][key]:.4f}" for c in cases] for key, label in TIMING_LABELS.items()
    ]
    table = TableData(
        "table4_4_bench",
        f"Table 4.4: time per step, {platform.processor() or platform.machine()}",
        header,
        rows,
    )
    Console().print(table.rich())
    for mode, b in cases:
        t = times[(mode, b)]
        verdict = "<=" if t["pareto"] <= t["sckf"] else ">"
        pareto, sckf = t["pareto"], t["sckf"]
        print(f"{mode}, B={b}: Pareto {pareto:.4f} ms {verdict} SC-KF {sckf:.4f} ms per step")
    if args.out is not None:
        table.write(args.out)


if __name__ == "__main__":
    main()
