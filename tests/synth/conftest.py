"""Small exact (noise-free) sequences shared by the synth tests."""

from __future__ import annotations

from pathlib import Path

import pytest
from mavcore.camera import PinholeCamera
from mavcore.synth import generate_sequence

# A quarter-resolution camera keeps the tests fast; geometry is resolution-independent.
SMALL_CAMERA = PinholeCamera.preset("ros_default").scaled(0.25)


@pytest.fixture(scope="session")
def exact_mav(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("synth") / "mav"
    return generate_sequence("mav", out, seed=1, n_frames=150, noise=False, camera=SMALL_CAMERA)


@pytest.fixture(scope="session")
def exact_two(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("synth") / "two"
    return generate_sequence(
        "two_vehicles", out, seed=2, n_frames=3, noise=False, camera=SMALL_CAMERA
    )
