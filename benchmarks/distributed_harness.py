"""Processes and sequences of the distributed-map tests and benchmark: free loopback
ports, `python -m mavcore ...` subprocesses that are always stopped, a TUM
sub-sequence (a second vehicle flying part of the first one's path)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mavcore
import yaml


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Processes:
    """Started `python -m mavcore ...` processes (output in ``log_dir``); stop_all
    sends SIGTERM, then SIGKILL to whatever has not ended within 10 s."""

    def __init__(self, log_dir: Path):
        self.log_dir = log_dir
        self.started: list[subprocess.Popen] = []
        self._logs: dict[int, Path] = {}

    def start(self, name: str, *args: str) -> subprocess.Popen:
        # The children import the mavcore this process imported (the installed package
        # in CI, python/ of a dev tree): the source tree alone has no compiled _core.
        env = dict(os.environ, PYTHONPATH=str(Path(mavcore.__file__).resolve().parents[1]))
        path = self.log_dir / f"{name}-{len(self.started)}.log"
        with path.open("wb") as log:
            p = subprocess.Popen(
                [sys.executable, "-m", "mavcore", *args],
                stdout=log,
                stderr=subprocess.STDOUT,
                env=env,
            )
        self._logs[p.pid] = path
        self.started.append(p)
        return p

    def log(self, p: subprocess.Popen) -> str:
        return self._logs[p.pid].read_text(errors="replace")

    def stop_all(self) -> None:
        for p in self.started:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in self.started:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)


def sub_sequence(seq: Path, out: Path, first: int) -> Path:
    """A TUM folder of ``seq``'s frames from ``first`` on, its images linked."""
    out.mkdir(parents=True, exist_ok=True)
    for name in ("camera.yaml", "groundtruth.txt"):
        (out / name).write_text((seq / name).read_text())
    for listing in ("rgb.txt", "depth.txt"):
        lines = (seq / listing).read_text().splitlines()
        header = [ln for ln in lines if ln.startswith("#")]
        frames = [ln for ln in lines if ln and not ln.startswith("#")][first:]
        (out / listing).write_text("\n".join(header + frames) + "\n")
        (out / listing.removesuffix(".txt")).mkdir(exist_ok=True)
        for ln in frames:
            rel = ln.split()[1]
            if not (out / rel).exists():
                (out / rel).symlink_to(seq / rel)
    return out


def wait_until(condition: Callable[[], bool], timeout: float, poll: float = 0.05) -> bool:
    """Polls ``condition`` until true or ``timeout`` seconds passed."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(poll)
    return bool(condition())


def read_yaml(path: Path) -> dict[str, Any]:
    """The YAML mapping at ``path``; empty while it does not exist (yet)."""
    try:
        return yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError):
        return {}


def serve_args(endpoint: str, map_dir: Path, config: Path) -> list[str]:
    return ["serve", "--listen", endpoint, "--map", str(map_dir), "--config", str(config)]


def vehicle_args(seq: Path, endpoint: str, name: str, out: Path, config: Path) -> list[str]:
    return [
        "slam", str(seq), "--connect", endpoint, "--vehicle", name,
        "--config", str(config), "--out", str(out), "--no-progress",
    ]  # fmt: skip
