"""Shared fixtures: the real sensor data folder (skipped with a reason when absent)."""

from __future__ import annotations

from pathlib import Path

import pytest
from mavcore.paths import shared_data_dir


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``$MAVCORE_DATA`` or ``../shared/data``; tests using it skip when it is absent."""
    path = shared_data_dir()
    if path is None:
        pytest.skip("real sensor data not found: set MAVCORE_DATA to the shared data folder")
    return path


@pytest.fixture(scope="session")
def euroc_v101(shared_data: Path) -> Path:
    path = shared_data / "euroc" / "V1_01_easy"
    if not path.is_dir():
        pytest.skip(f"EuRoC V1_01_easy not found under {shared_data}")
    return path


@pytest.fixture(scope="session")
def tum_fr1_xyz_excerpt(shared_data: Path) -> Path:
    path = shared_data / "tum" / "rgbd_dataset_freiburg1_xyz_excerpt"
    if not path.is_dir():
        pytest.skip(f"TUM freiburg1_xyz excerpt not found under {shared_data}")
    return path
