"""Which reader a file or folder needs: the one place where mavcore tells sequence
and trajectory formats apart (TUM RGB-D, EuRoC/ASL)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal, Union

from mavcore.errors import DataFormatError
from mavcore.io.euroc import EurocSequence, read_asl_groundtruth
from mavcore.io.trajectory import Trajectory, read_tum_trajectory
from mavcore.io.tum import TumSequence

SequenceFormat = Literal["tum", "euroc"]
Dataset = Union[TumSequence, EurocSequence]


def detect_format(path: str | Path) -> SequenceFormat:
    """``"tum"`` for a folder with ``rgb.txt``, ``"euroc"`` for one with ``mav0/cam0``
    (or ``cam0``: the ``mav0`` folder itself)."""
    path = Path(path)
    if not path.exists():
        raise DataFormatError(path, "sequence folder not found")
    if (path / "rgb.txt").is_file():
        return "tum"
    if (path / "mav0" / "cam0").is_dir() or (path / "cam0").is_dir():
        return "euroc"
    raise DataFormatError(path, "neither a TUM folder (rgb.txt) nor an EuRoC folder (mav0/cam0)")


def read_dataset(path: str | Path) -> Dataset:
    """The folder's own reader (:class:`TumSequence` or :class:`EurocSequence`), with
    every stream it has: what ``mavcore info`` reports."""
    if detect_format(path) == "tum":
        return TumSequence(path)
    return EurocSequence(path)


def read_trajectory(path: str | Path) -> Trajectory:
    """A trajectory in TUM format, or an EuRoC/ASL ground-truth csv (``.csv``: ns,
    position, quaternion w x y z, ...)."""
    path = Path(path)
    if path.suffix.lower() == ".csv":
        return read_asl_groundtruth(path)[0]
    return read_tum_trajectory(path)
