"""mavcore: vision-based autonomy for micro aerial vehicles.

The performance core is C++ (``mavcore._core``, private); this package is the
typed public API around it. Capability sub-packages: ``io`` (TUM RGB-D and
EuRoC/ASL data), ``synth`` (synthetic RGB-D + IMU sequences), ``eval``
(trajectory metrics), ``features`` (FAST/AGAST corners), and the areas added
by later capabilities (``slam``, ``mapping``, ``flow``, ``servo``, ``fusion``).
"""

from __future__ import annotations

__version__ = "0.1.0"

try:
    from mavcore import _core  # noqa: F401
except ImportError as exc:  # pragma: no cover - only on a broken install
    raise ImportError(
        "mavcore's compiled core (mavcore._core) could not be imported. Build and install "
        "the package with 'pip install .' (system libraries: scripts/install-system-deps.sh). "
        f"Original error: {exc}"
    ) from exc

from mavcore.camera import PinholeCamera  # noqa: E402
from mavcore.errors import DataFormatError  # noqa: E402


def linked_libraries() -> dict[str, str]:
    """Versions of the C++ libraries the core was built against."""
    return dict(_core.linked_libraries)


__all__ = ["PinholeCamera", "DataFormatError", "linked_libraries", "__version__"]
