"""The machine, versions and git commit a reproduction ran on (shown in the reports)."""

from __future__ import annotations

import os
import platform
import subprocess
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

from mavcore.paths import project_root

PACKAGES = ("numpy", "scipy", "opencv-python-headless", "matplotlib", "evo", "rich", "jinja2")


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _git(*args: str) -> str | None:
    root = project_root()
    if root is None:
        return None
    try:
        res = subprocess.run(
            ["git", "-C", str(root), *args], capture_output=True, text=True, check=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return res.stdout.strip()


def git_commit() -> dict[str, Any]:
    """Commit, branch and whether the checkout has uncommitted changes (None outside a
    git checkout, e.g. an installed package)."""
    commit = _git("rev-parse", "HEAD")
    if commit is None:
        return {"commit": None, "branch": None, "dirty": None}
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {
        "commit": commit,
        "branch": _git("rev-parse", "--abbrev-ref", "HEAD"),
        "dirty": bool(status),
    }


def environment() -> dict[str, Any]:
    import mavcore

    versions: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    try:
        libraries = mavcore.linked_libraries()
    except Exception:  # the extension reports what it can; the report must not fail on it
        libraries = {}
    load = os.getloadavg() if hasattr(os, "getloadavg") else (None, None, None)
    return {
        "date_utc": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M:%S"),
        "host": platform.node(),
        "cpu": _cpu_model(),
        "cpus": os.cpu_count(),
        "load_average_1_5_15": [round(x, 2) for x in load if x is not None],
        "system": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "mavcore": mavcore.__version__,
        "git": git_commit(),
        "packages": versions,
        "linked_libraries": libraries,
    }
