"""Where mavcore finds the shared real sensor data and keeps its cache."""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def project_root() -> Path | None:
    """The source checkout this package runs from, if any (None when installed)."""
    for parent in PACKAGE_DIR.parents:
        if (parent / "pyproject.toml").is_file() and (parent / "cpp").is_dir():
            return parent
    return None


def shared_data_dir() -> Path | None:
    """The real sensor data folder: ``$MAVCORE_DATA``, else ``../shared/data`` next to
    the checkout (or the current directory). None when absent."""
    env = os.environ.get("MAVCORE_DATA")
    if env:
        path = Path(env).expanduser()
        return path if path.is_dir() else None
    candidates = [Path.cwd() / ".." / "shared" / "data"]
    root = project_root()
    if root is not None:
        candidates.insert(0, root.parent / "shared" / "data")
    for cand in candidates:
        if cand.is_dir():
            return cand.resolve()
    return None


def cache_dir() -> Path:
    """Writable cache for rendered sequences: ``$MAVCORE_CACHE`` or ``~/.cache/mavcore``."""
    env = os.environ.get("MAVCORE_CACHE")
    path = Path(env).expanduser() if env else Path.home() / ".cache" / "mavcore"
    path.mkdir(parents=True, exist_ok=True)
    return path
