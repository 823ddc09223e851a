"""Running the distributed map: a vehicle over a recorded sequence, and the server
until SIGTERM / SIGINT."""

from __future__ import annotations

import signal
import threading
import time
from pathlib import Path
from typing import Any, cast

import yaml

from mavcore.io.sequence import RgbdSequence, prefetch
from mavcore.net.server import MapServer
from mavcore.net.transport import NetConfig
from mavcore.net.vehicle import Vehicle
from mavcore.report import progress_bar
from mavcore.slam.config import SlamConfig
from mavcore.slam.run import SlamRun
from mavcore.slam.system import SlamEstimate


def run_vehicle(
    seq: RgbdSequence,
    config: SlamConfig,
    name: str,
    net: NetConfig,
    progress: bool = True,
    flush_s: float = 30.0,
    fps: float | None = None,
) -> tuple[SlamRun, dict[str, Any]]:
    """Track ``seq`` as vehicle ``name`` of the map server at ``net.connect``; at the
    end wait up to ``flush_s`` for the server to acknowledge every keyframe. Returns
    the run (its ``slam`` is the :class:`Vehicle`: its replica map) and the link's
    metrics. ``fps``: frames are fed at this rate, as a camera delivers them (a frame
    tracked late is not waited for); None: as fast as they are tracked."""
    depth_needed = config.mode != "mono"
    estimates: list[SlamEstimate] = []
    with Vehicle(name, seq.camera, config, net) as vehicle:
        start = time.perf_counter()
        label = f"slam {seq.name} as {name} [{config.mode}]"
        with progress_bar(progress) as bar:
            task = bar.add_task(label, total=len(seq))
            for i, (t, image, depth) in enumerate(prefetch(seq)):
                if fps is not None:
                    wait = start + i / fps - time.perf_counter()
                    if wait > 0:
                        time.sleep(wait)
                estimates.append(vehicle.track(image, depth if depth_needed else None, t))
                if i % 10 == 0 or i == len(seq) - 1:
                    bar.update(task, completed=i + 1, description=f"{label} {estimates[-1].state}")
        wall = time.perf_counter() - start
        vehicle.flush(flush_s)
        run = SlamRun(cast(Any, vehicle), estimates, wall)
        return run, vehicle.metrics()


def serve(map_dir: Path, net: NetConfig, config: SlamConfig) -> MapServer:
    """The map server until SIGTERM or SIGINT (then it stops cleanly: the map on disk
    is the last saved batch; nothing acknowledged is lost)."""
    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGTERM, signal.SIGINT)}
    server = MapServer(map_dir, net, config)
    try:
        server.serve(stop)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    return server


def write_link_metrics(out: Path, link: dict[str, Any]) -> dict[str, Any]:
    """Adds the link's counts to ``out/metrics.yaml``."""
    path = out / "metrics.yaml"
    metrics = yaml.safe_load(path.read_text()) or {}
    metrics.update(link)
    path.write_text(yaml.safe_dump(metrics, sort_keys=False))
    return metrics
