"""The reproduction items: one per group of thesis tables and figures that one run of a
capability produces (e.g. the asynchronous fusion run gives Tables 4.2-4.3 and Figs 4.4,
4.6, 4.7). An item knows its thesis chapter, the artefacts it covers, the function that
regenerates them from mavcore's own APIs, its quick and full parameters, and what its
result depends on (for the cache key)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from mavcore.report import TableData, plain

#: What happened to an item in a reproduction run.
Status = Literal["regenerated", "cached", "not built yet", "no data", "failed"]


@dataclass
class ItemContext:
    """What an item's function gets: its parameters, its output folder (figures and
    tables are written there; figure names are relative to it), the real-data folder
    and a callback reporting progress (fraction of the item done, short note)."""

    params: dict[str, Any]
    out: Path
    data: Path | None
    advance: Callable[[float, str], None] = field(default=lambda fraction, note: None)


@dataclass
class ItemOutput:
    """An item's result: our tables (rows as text, the thesis' numbers beside ours where
    the area's table has them), figure file names relative to the item folder, the numbers
    the claims read (``values``), and notes (what was run, what is missing)."""

    tables: list[TableData] = field(default_factory=list)
    figures: list[str] = field(default_factory=list)
    values: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    #: "regenerated", or "no data" when the real data the item needs is absent.
    status: Status = "regenerated"

    def to_json(self) -> dict[str, Any]:
        return {
            "tables": [
                {"name": t.name, "title": t.title, "header": t.header, "rows": t.rows}
                for t in self.tables
            ],
            "figures": list(self.figures),
            "values": {str(k): v for k, v in plain(self.values).items()},
            "notes": list(self.notes),
            "status": self.status,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> ItemOutput:
        tables = [TableData(t["name"], t["title"], t["header"], t["rows"]) for t in data["tables"]]
        return cls(tables, data["figures"], data["values"], data["notes"], data["status"])


Runner = Callable[[ItemContext], ItemOutput]


@dataclass(frozen=True)
class Item:
    """One reproduction item.

    ``run`` is None for an item whose capability is not built yet: it is reported as
    such, never with numbers. ``sources`` are the ``mavcore`` subpackages / modules whose
    files key the cache, ``uses_core`` adds the compiled extension, ``data`` the real-data
    folders (relative to ``MAVCORE_DATA``) the item reads; without them it is "no data"."""

    id: str
    title: str
    chapter: int
    area: str
    covers: tuple[str, ...]
    run: Runner | None
    quick: dict[str, Any]
    full: dict[str, Any]
    sources: tuple[str, ...] = ()
    uses_core: bool = False
    data: tuple[str, ...] = ()
    #: The thesis' own numbers for this item's artefacts (shown beside ours).
    thesis: tuple[TableData, ...] = ()

    def params(self, quick: bool) -> dict[str, Any]:
        return dict(self.quick if quick else self.full)

    @property
    def real_data(self) -> bool:
        return bool(self.data)


CHAPTERS = {
    2: "Chapter 2: reactive navigation from optical flow and IMU, visual servoing",
    3: "Chapter 3: RGB-D SLAM, maps, supervision and planning",
    4: "Chapter 4: Pareto visual-inertial fusion",
}

#: Areas accepted by ``--only`` (an item's ``area``).
AREAS = ("flow", "servo", "slam", "mapping", "planning", "fusion")


def select(items: list[Item], only: list[str] | None) -> list[Item]:
    """The items of the given areas (all when ``only`` is empty); an unknown area is a
    ValueError naming the known ones."""
    if not only:
        return list(items)
    unknown = [a for a in only if a not in AREAS]
    if unknown:
        raise ValueError(f"--only: unknown area {', '.join(unknown)} (known: {', '.join(AREAS)})")
    return [i for i in items if i.area in only]
