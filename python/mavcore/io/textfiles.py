"""Line-oriented numeric text files (TUM lists, trajectories, IMU csv) with errors that
name the file and line, and checks that nothing is silently dropped."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from mavcore.errors import DataFormatError

# Seconds since the epoch stay below 1e10 until 2286; nanoseconds since the epoch are
# above 1e17. Anything above this is taken as nanoseconds given where seconds belong.
_NANOSECOND_LIMIT = 1e12


def read_text_file(path: Path, what: str = "file") -> str:
    """The UTF-8 text of ``path``; a missing, unreadable or binary file is a
    :class:`DataFormatError` (with the line of the first byte that is not UTF-8)."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise DataFormatError(path, f"{what} not found") from None
    except OSError as exc:
        raise DataFormatError(path, f"cannot read {what}: {exc.strerror}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise DataFormatError(
            path, f"{what} is not UTF-8 text (byte 0x{data[exc.start]:02x})", line
        ) from None


def iter_rows(
    path: Path, comment: str = "#", delimiter: str | None = None
) -> Iterator[tuple[int, list[str]]]:
    """(line number, fields) of each non-empty, non-comment line.

    A first data line that is a column header (``timestamp filename``, as in some
    copies of the TUM lists) is recognised by its first word and passed over."""
    text = read_text_file(path)
    first = True
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith(comment):
            continue
        fields = line.split(delimiter) if delimiter else line.replace(",", " ").split()
        if first and fields and fields[0].lower().startswith(("timestamp", "time")):
            first = False
            continue
        first = False
        yield number, [f.strip() for f in fields]


def read_numeric_table(
    path: str | Path, columns: int, comment: str = "#", delimiter: str | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Rows of exactly ``columns`` floats. Returns (table (N, columns), line numbers (N,))."""
    path = Path(path)
    rows: list[list[float]] = []
    lines: list[int] = []
    for number, fields in iter_rows(path, comment, delimiter):
        if len(fields) != columns:
            raise DataFormatError(
                path,
                f"expected {columns} values, found {len(fields)}: {' '.join(fields)!r}",
                number,
            )
        try:
            rows.append([float(f) for f in fields])
        except ValueError:
            raise DataFormatError(
                path, f"non-numeric value in {' '.join(fields)!r}", number
            ) from None
        lines.append(number)
    table = np.array(rows, dtype=float).reshape(-1, columns)
    if not np.all(np.isfinite(table)):
        bad = int(np.argwhere(~np.isfinite(table))[0, 0])
        raise DataFormatError(path, "non-finite value (nan or inf)", lines[bad])
    return table, np.array(lines, dtype=int)


def check_timestamps(path: Path, stamps: np.ndarray, lines: np.ndarray, unit: str = "s") -> None:
    """Strictly increasing timestamps in the expected unit, else a DataFormatError.

    ``unit='s'``: values that look like nanoseconds are reported as an ns/s confusion;
    ``unit='ns'``: values that look like seconds are.
    """
    if stamps.size == 0:
        return
    if unit == "s" and np.max(stamps) > _NANOSECOND_LIMIT:
        i = int(np.argmax(stamps > _NANOSECOND_LIMIT))
        raise DataFormatError(
            path,
            f"timestamp {stamps[i]:.0f} looks like nanoseconds where seconds are expected "
            "(ns/s confusion: divide by 1e9)",
            int(lines[i]),
        )
    # Nanoseconds of a clock started at boot or at 0 stay below the limit too: a stream
    # entirely below it is seconds only if its steps are sub-microsecond as nanoseconds.
    small = stamps < _NANOSECOND_LIMIT
    relative_ns = (
        stamps.size > 1 and bool(np.all(small)) and float(np.median(np.diff(stamps))) >= 1e3
    )
    if unit == "ns" and np.any(small) and not relative_ns:
        i = int(np.argmax(small))
        raise DataFormatError(
            path,
            f"timestamp {stamps[i]:.6f} looks like seconds where nanoseconds are expected "
            "(ns/s confusion)",
            int(lines[i]),
        )
    steps = np.diff(stamps)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise DataFormatError(
            path,
            f"timestamps not strictly increasing: {stamps[i]!r} after {stamps[i - 1]!r}",
            int(lines[i]),
        )
