"""Generated sequences for the SLAM tests (rendered once per session, in tmp)."""

from __future__ import annotations

from pathlib import Path

import pytest


def _generate(root: Path, name: str, noise: bool) -> Path:
    from mavcore.synth import generate_sequence

    # 60 frames at 15 Hz after the preset's 3 s start ramp: 4 s of real motion.
    return generate_sequence(
        "xyz", root / name, seed=1, n_frames=60, noise=noise, fps=15.0, first_frame_s=3.0
    )


@pytest.fixture(scope="session")
def xyz_clean(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Exact images and depth."""
    return _generate(tmp_path_factory.mktemp("slam"), "xyz_clean", noise=False)


@pytest.fixture(scope="session")
def xyz_noisy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Kinect depth noise, image noise and optics blur."""
    return _generate(tmp_path_factory.mktemp("slam"), "xyz_noisy", noise=True)
