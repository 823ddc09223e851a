"""The vehicle's uplink thread: a keyframe that cannot be encoded stops the vehicle
with the cause instead of being skipped (the server takes keyframes in sequence, so a
skipped number would stall every later keyframe)."""

from __future__ import annotations

import time

import numpy as np
import pytest
from mavcore.camera import PinholeCamera
from mavcore.net.transport import NetConfig, Transport
from mavcore.net.vehicle import Vehicle
from mavcore.slam.config import SlamConfig


def test_an_encoding_failure_stops_the_vehicle_with_its_cause(endpoint: str) -> None:
    camera = PinholeCamera.preset("ros_default").scaled(0.25)
    with Transport(NetConfig(mode="router", listen=[endpoint])):
        vehicle = Vehicle(
            "uav1", camera, SlamConfig(), NetConfig(mode="client", connect=[endpoint])
        )
        try:

            def broken(seq: int, candidate: dict) -> bytes:
                raise ValueError("no codec for this candidate")

            vehicle._encode = broken  # type: ignore[method-assign]
            seq = vehicle._send({})
            # Counted in flight until the failure is known, never silently released.
            assert vehicle.unacknowledged() == 1
            with pytest.raises(RuntimeError, match="could not be encoded") as waited:
                vehicle.wait_acknowledged(seq, timeout_s=5.0)
            assert isinstance(waited.value.__cause__, ValueError)
            image = np.zeros((camera.height, camera.width), np.uint8)
            with pytest.raises(RuntimeError, match="could not be encoded"):
                vehicle.track(image, None, time.time())
        finally:
            vehicle.close()
