"""Shared fixtures: the real sensor data folder (skipped with a reason when absent;
a failure instead with ``MAVCORE_REQUIRE_DATA=1``, as CI sets it), and the generated
sequences of the SLAM and distributed-map tests (rendered once per session, in tmp)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from mavcore.paths import shared_data_dir


def _missing(reason: str) -> None:
    """Skip, or fail where the real data must be there (CI: a vanished data folder
    must not turn the real-data tests into silent skips)."""
    if os.environ.get("MAVCORE_REQUIRE_DATA") == "1":
        pytest.fail(f"MAVCORE_REQUIRE_DATA=1 but {reason}", pytrace=False)
    pytest.skip(reason)


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``$MAVCORE_DATA`` or ``../shared/data``; tests using it skip when it is absent."""
    path = shared_data_dir()
    if path is None:
        _missing("real sensor data not found: set MAVCORE_DATA to the shared data folder")
    return path


@pytest.fixture(scope="session")
def euroc_v101(shared_data: Path) -> Path:
    path = shared_data / "euroc" / "V1_01_easy"
    if not path.is_dir():
        _missing(f"EuRoC V1_01_easy not found under {shared_data}")
    return path


@pytest.fixture(scope="session")
def tum_fr1_xyz_excerpt(shared_data: Path) -> Path:
    path = shared_data / "tum" / "rgbd_dataset_freiburg1_xyz_excerpt"
    if not path.is_dir():
        _missing(f"TUM freiburg1_xyz excerpt not found under {shared_data}")
    return path


@pytest.fixture(scope="session")
def seven_scenes_redkitchen(shared_data: Path) -> Path:
    """The moving hand-held Kinect sequence (500 frames of 7-Scenes redkitchen)."""
    path = shared_data / "7scenes" / "redkitchen_frames_000-499"
    if not path.is_dir():
        _missing(f"7-Scenes redkitchen_frames_000-499 not found under {shared_data}")
    return path


def _generate(root: Path, name: str, noise: bool) -> Path:
    from mavcore.synth import generate_sequence

    # 60 frames at 15 Hz after the preset's 3 s start ramp: 4 s of real motion.
    return generate_sequence(
        "xyz", root / name, seed=1, n_frames=60, noise=noise, fps=15.0, first_frame_s=3.0
    )


def _generated_once(tmp_path_factory: pytest.TempPathFactory, name: str, noise: bool) -> Path:
    """The sequence rendered once per test run, not once per xdist worker: the first
    worker that needs it renders it into the run's shared temporary folder under a
    file lock; the others wait for the lock and reuse it."""
    import fcntl

    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent  # pytest-N/, shared by the workers' popen-gwK/ folders
    folder = root / "generated-sequences"
    folder.mkdir(exist_ok=True)
    with open(folder / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        done = folder / f"{name}.done"
        if not done.exists():
            _generate(folder, name, noise)
            done.touch()
    return folder / name


@pytest.fixture(scope="session")
def xyz_clean(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Exact images and depth."""
    return _generated_once(tmp_path_factory, "xyz_clean", noise=False)


@pytest.fixture(scope="session")
def xyz_noisy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Kinect depth noise, image noise and optics blur."""
    return _generated_once(tmp_path_factory, "xyz_noisy", noise=True)
