"""Fuzzing every loader and every public array-taking binding of mavcore.

    python benchmarks/fuzz.py [-n 10000] [--timeout 10] [--only NAME ...]

Each target runs in a worker subprocess that reports every input's outcome; a worker
that dies (a crash: abort, segfault, std::terminate) or stops answering within
``--timeout`` seconds (a hang) is counted against the input it was on, and a new
worker goes on from the next one. Inputs are reproducible: input ``i`` of a target is
mutation ``i`` of its seed (``--worker NAME i`` replays one and shows its error).

Per target the table gives: inputs tried, loaded or accepted (ok), clean errors (the
typed errors: DataFormatError for loaders, ValueError/TypeError for bindings), other
exceptions (a bug: e.g. IndexError), crashes and hangs. Target: 0 / 0 / 0.
"""

from __future__ import annotations

import argparse
import os
import select
import subprocess
import sys
import tempfile
import time
import traceback
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fuzz_targets import BINDING_ERRORS, BINDINGS, LOADER_ERRORS, LOADERS, mutate  # noqa: E402


def run_one(name: str, index: int, workdir: Path, seeds: dict[str, bytes]) -> tuple[str, str]:
    """(outcome, detail) of input ``index`` of target ``name``."""
    rng = np.random.default_rng([hash_name(name), index])
    clean = LOADER_ERRORS if name in LOADERS else BINDING_ERRORS
    try:
        if name in LOADERS:
            target = LOADERS[name]
            if name not in seeds:
                folder = workdir / name
                folder.mkdir(parents=True, exist_ok=True)
                path = target.seed(folder)
                seeds[name] = path.read_bytes()
                seeds[name + ":path"] = str(path).encode()
            path = Path(seeds[name + ":path"].decode())
            data = mutate(seeds[name], rng)
            if target.fix is not None:
                data = target.fix(data)
            path.write_bytes(data)
            target.load(path)
        else:
            BINDINGS[name](rng)
    except clean as exc:
        return "clean", f"{type(exc).__name__}: {exc}"[:300]
    except Exception as exc:  # noqa: BLE001  (every other exception is what we look for)
        return "other", "".join(traceback.format_exception_only(type(exc), exc)).strip()[:300]
    return "ok", ""


def hash_name(name: str) -> int:
    return sum((i + 1) * ord(c) for i, c in enumerate(name))


def worker(name: str, start: int, count: int) -> None:
    """Runs inputs start..start+count-1, one line each: 'index outcome detail'."""
    import cv2

    cv2.setNumThreads(1)
    seeds: dict[str, bytes] = {}
    with tempfile.TemporaryDirectory(prefix="mavcore-fuzz-") as tmp:
        for i in range(start, start + count):
            print(f"{i} start", flush=True)
            outcome, detail = run_one(name, i, Path(tmp), seeds)
            print(f"{i} {outcome} {detail}".replace("\n", " | "), flush=True)


def fuzz_target(name: str, n: int, timeout: float) -> dict:
    """Runs n inputs in worker subprocesses; counts outcomes, crashes and hangs."""
    counts: Counter[str] = Counter()
    examples: dict[str, str] = {}
    next_index = 0
    start_time = time.perf_counter()
    while next_index < n:
        # The worker's stderr goes to a file, not a pipe: libraries print a line per bad
        # input there (libpng: ~22 bytes each), and an unread pipe fills after ~3000
        # inputs and blocks the worker, which looked like a hang.
        errors = tempfile.TemporaryFile(mode="w+")
        proc = subprocess.Popen(
            [sys.executable, __file__, "--worker", name, str(next_index), str(n - next_index)],
            stdout=subprocess.PIPE,
            stderr=errors,
            text=True,
            bufsize=1,
        )
        assert proc.stdout is not None
        current = None
        while True:
            # Importing mavcore and writing the seed may take long on a loaded machine:
            # only an input that does not finish within the timeout is a hang.
            ready, _, _ = select.select(
                [proc.stdout], [], [], timeout if current is not None else 300
            )
            if not ready:  # no answer within the timeout: a hang
                proc.kill()
                proc.wait()
                counts["hang"] += 1
                examples.setdefault("hang", f"input {current}")
                next_index = (current if current is not None else next_index) + 1
                break
            line = proc.stdout.readline()
            if not line:  # the worker died
                code = proc.wait()
                if current is not None:
                    counts["crash"] += 1
                    errors.seek(0)
                    err = errors.read().strip().splitlines()
                    examples.setdefault("crash", f"input {current} (exit {code}): {err[-1:]}")
                    next_index = current + 1
                else:
                    next_index = n
                break
            index, outcome, *detail = line.rstrip("\n").split(" ", 2)
            if outcome == "start":
                current = int(index)
                continue
            counts[outcome] += 1
            if outcome == "other":
                examples.setdefault("other", f"input {index}: {detail[0] if detail else ''}")
            current = None
            next_index = int(index) + 1
        proc.stdout.close()
        errors.close()
    counts["seconds"] = round(time.perf_counter() - start_time)
    return {"counts": counts, "examples": examples}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-n", type=int, default=10000, help="inputs per target")
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds per input")
    parser.add_argument("--only", nargs="*", help="targets to run (default: all)")
    parser.add_argument("--worker", nargs=3, metavar=("NAME", "START", "COUNT"), help="internal")
    parser.add_argument("--replay", nargs=2, metavar=("NAME", "INDEX"), help="one input")
    args = parser.parse_args()
    if args.worker:
        worker(args.worker[0], int(args.worker[1]), int(args.worker[2]))
        return
    if args.replay:
        with tempfile.TemporaryDirectory() as tmp:
            print(run_one(args.replay[0], int(args.replay[1]), Path(tmp), {}))
        return
    names = args.only or [*LOADERS, *BINDINGS]
    header = (
        f"| {'target':38} | tried | ok | clean errors | other exceptions | crashes | hangs | s |"
    )
    print(header)
    print("|" + "|".join("-" * (len(c)) for c in header.split("|")[1:-1]) + "|")
    total: Counter[str] = Counter()
    found: list[str] = []
    for name in names:
        r = fuzz_target(name, args.n, args.timeout)
        c = r["counts"]
        tried = c["ok"] + c["clean"] + c["other"] + c["crash"] + c["hang"]
        total.update({k: v for k, v in c.items() if k != "seconds"})
        print(
            f"| {name:38} | {tried} | {c['ok']} | {c['clean']} | {c['other']} | "
            f"{c['crash']} | {c['hang']} | {c['seconds']} |",
            flush=True,
        )
        found += [f"{name}: {kind}: {text}" for kind, text in r["examples"].items()]
    for line in found:
        print(line)
    bad = total["other"] + total["crash"] + total["hang"]
    print(f"{bad} failing inputs over {len(names)} targets")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    main()
