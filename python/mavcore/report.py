"""What every area's reports share: one progress bar, one matplotlib setup (``Agg``,
PNG files), one small table written as markdown and CSV and printed with rich, one way
of printing a metrics dictionary. The areas' own ``report.py`` modules compute their
metrics and write their files with these."""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # rich and matplotlib are imported when a report is made
    import rich.progress
    import rich.table


def progress_bar(enabled: bool = True, transient: bool = False) -> rich.progress.Progress:
    """The progress bar of every long command: description, bar, percentage, elapsed
    and remaining time. Disabled, it is a silent no-op with the same methods, so callers
    never test whether there is a bar."""
    from rich.progress import (
        BarColumn,
        Progress,
        TaskProgressColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TaskProgressColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        disable=not enabled,
        transient=transient,
    )


def pyplot() -> ModuleType:
    """matplotlib's pyplot on the file-only ``Agg`` backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plain(x: Any) -> Any:
    """``x`` with numpy scalars and arrays as Python numbers and lists, recursively
    through dicts, lists and tuples (for YAML and JSON)."""
    import numpy as np

    if isinstance(x, dict):
        return {k: plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return x


def format_value(value: Any, float_format: str = ".4f") -> str:
    """A metric as a table cell: floats with ``float_format``, None as '-'."""
    if value is None:
        return "-"
    if isinstance(value, float):
        return format(value, float_format)
    if isinstance(value, Mapping):  # e.g. counts per LOST reason
        return ", ".join(f"{k} {format_value(v, float_format)}" for k, v in value.items()) or "-"
    return str(value)


def metrics_table(
    title: str,
    metrics: Mapping[str, Any],
    keys: Iterable[str] | None = None,
    float_format: str = ".4f",
    header: bool = True,
) -> rich.table.Table:
    """A two-column rich table of ``metrics`` (only ``keys``, in that order, when given;
    keys missing from ``metrics`` are left out)."""
    from rich.table import Table

    table = Table(title=title, show_header=header)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key in keys if keys is not None else metrics:
        if key in metrics:
            table.add_row(key, format_value(metrics[key], float_format))
    return table


@dataclass
class TableData:
    """A small table: written as markdown and CSV, printed with rich."""

    name: str
    title: str
    header: list[str]
    rows: list[list[str]]

    @classmethod
    def from_dicts(
        cls, name: str, title: str, rows: list[dict[str, Any]], float_format: str = ".3g"
    ) -> TableData:
        """One row per dictionary, the first one's keys as the header."""
        header = list(rows[0]) if rows else []
        cells = [[format_value(r.get(k), float_format) for k in header] for r in rows]
        return cls(name, title, header, cells)

    def markdown(self, title: bool = True) -> str:
        def row(cells: list[str]) -> str:  # a literal | inside a cell must be escaped
            return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

        lines = [f"**{self.title}**", ""] if title else []
        lines += [row(self.header), "|" + "---|" * len(self.header)]
        lines += [row(r) for r in self.rows]
        return "\n".join(lines) + "\n"

    def write(self, out_dir: Path) -> None:
        """``<name>.md`` and ``<name>.csv`` in ``out_dir``."""
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / f"{self.name}.md").write_text(self.markdown())
        with (out_dir / f"{self.name}.csv").open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(self.header)
            w.writerows(self.rows)

    def rich(self) -> rich.table.Table:
        from rich.table import Table

        table = Table(title=self.title)
        for h in self.header:
            table.add_column(h)
        for r in self.rows:
            table.add_row(*r)
        return table


__all__ = ["TableData", "format_value", "metrics_table", "plain", "progress_bar", "pyplot"]
