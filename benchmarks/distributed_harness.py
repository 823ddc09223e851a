"""Processes and sequences of the distributed-map tests and benchmark: free loopback
ports, `python -m mavcore ...` subprocesses that are always stopped, a TUM
sub-sequence (a second vehicle flying part of the first one's path), and a TCP relay
whose link can be cut (a radio link that drops for seconds)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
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


class LinkRelay:
    """A TCP relay on 127.0.0.1 between a vehicle and the server (the vehicle connects
    to :attr:`endpoint`), whose link can be cut: :meth:`down` stops forwarding in both
    directions (nothing is read, so the senders' TCP stalls as over a radio link that
    went silent; Zenoh sees no keep-alive and the leases (0.8 s) expire at both ends) and
    closes the connections made during the outage at once; :meth:`up` resets the
    stalled connections (both Zenoh ends have closed their sessions by then) and
    forwards the new ones again. No root needed (no iptables/netem here)."""

    def __init__(self, target_port: int):
        self.target = ("127.0.0.1", target_port)
        self._listener = socket.create_server(("127.0.0.1", 0))
        self.port = int(self._listener.getsockname()[1])
        self._flowing = threading.Event()
        self._flowing.set()
        self._lock = threading.Lock()
        self._links: list[tuple[socket.socket, socket.socket]] = []
        self._closed = False
        self.connections = 0  # forwarded connections (the vehicle's reconnections count)
        threading.Thread(target=self._accept, daemon=True).start()

    @property
    def endpoint(self) -> str:
        return f"tcp/127.0.0.1:{self.port}"

    def down(self) -> None:
        self._flowing.clear()

    def up(self) -> None:
        with self._lock:
            stalled, self._links = self._links, []
        for pair in stalled:
            self._reset(pair)
        self._flowing.set()

    def close(self) -> None:
        self._closed = True
        self._listener.close()
        self.up()

    def _accept(self) -> None:
        while not self._closed:
            try:
                client, _ = self._listener.accept()
            except OSError:
                return
            if not self._flowing.is_set():
                client.close()  # no link: the vehicle's connection attempt fails
                continue
            try:
                server = socket.create_connection(self.target, timeout=5)
            except OSError:
                client.close()
                continue
            server.settimeout(None)
            pair = (client, server)
            with self._lock:
                self._links.append(pair)
                self.connections += 1
            for src, dst in ((client, server), (server, client)):
                threading.Thread(target=self._pump, args=(src, dst, pair), daemon=True).start()

    def _pump(
        self, src: socket.socket, dst: socket.socket, pair: tuple[socket.socket, socket.socket]
    ) -> None:
        try:
            while True:
                self._flowing.wait()
                data = src.recv(65536)
                if not data:
                    break
                while not self._flowing.is_set():  # cut while this chunk was read
                    time.sleep(0.01)
                    if pair not in self._links:
                        return
                dst.sendall(data)
        except OSError:
            pass
        self._reset(pair)

    @staticmethod
    def _reset(pair: tuple[socket.socket, socket.socket]) -> None:
        for s in pair:
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            s.close()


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
