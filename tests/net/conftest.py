"""Fixtures of the distributed-map tests: free loopback endpoints and subprocesses
that are always stopped (SIGTERM, then SIGKILL after 10 s), even when a test fails."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("zenoh", reason="the distributed map needs the `net` extra (eclipse-zenoh)")

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from distributed_harness import Processes, free_port  # noqa: E402


@pytest.fixture
def endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    procs = Processes(tmp_path)
    try:
        yield procs
    finally:
        procs.stop_all()
