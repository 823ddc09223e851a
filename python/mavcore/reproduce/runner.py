"""Runs the reproduction items (cached by input hash), checks the claims and writes the
reports: ``DIR/items/<id>/`` (each item's tables, figures, ``result.json``, ``log.txt``),
``DIR/claims.yaml`` / ``claims.md``, ``DIR/report.md``, ``DIR/index.html`` and
``DIR/reproduction.json`` (everything the reports show)."""

from __future__ import annotations

import contextlib
import json
import shutil
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mavcore.reproduce import cache
from mavcore.reproduce.claims import ClaimResult, check_claims
from mavcore.reproduce.environment import environment
from mavcore.reproduce.registry import Item, ItemContext, ItemOutput, Status, select

RESULT_FILE = "result.json"


@dataclass
class ItemRecord:
    """What happened to one item in this run."""

    item: Item
    params: dict[str, Any]
    status: Status
    output: ItemOutput | None = None
    key: str | None = None
    #: Seconds this run spent on the item (a cached item: copying it).
    seconds: float = 0.0
    #: Seconds the computation took when it was made (equal to ``seconds`` unless cached).
    compute_seconds: float | None = None
    error: str | None = None

    @property
    def folder(self) -> str:
        return f"items/{self.item.id}"

    def to_json(self) -> dict[str, Any]:
        i = self.item
        return {
            "id": i.id,
            "title": i.title,
            "chapter": i.chapter,
            "area": i.area,
            "covers": list(i.covers),
            "real_data": list(i.data),
            "params": self.params,
            "status": self.status,
            "key": self.key,
            "seconds": round(self.seconds, 2),
            "compute_seconds": None
            if self.compute_seconds is None
            else round(self.compute_seconds, 2),
            "error": self.error,
            "output": None if self.output is None else self.output.to_json(),
            "thesis_tables": [
                {"name": t.name, "title": t.title, "header": t.header, "rows": t.rows}
                for t in i.thesis
            ],
        }


@dataclass
class Reproduction:
    """A finished run: items, claims, environment, the mode and its wall duration."""

    out: Path
    quick: bool
    records: list[ItemRecord]
    claims: list[ClaimResult]
    environment: dict[str, Any]
    seconds: float
    only: list[str] = field(default_factory=list)
    jobs: int = 1
    #: CPU seconds of this process and its finished children (the worker processes).
    cpu_seconds: float | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "mode": "quick" if self.quick else "full",
            "only": self.only,
            "seconds": round(self.seconds, 1),
            "jobs": self.jobs,
            "cpu_seconds": None if self.cpu_seconds is None else round(self.cpu_seconds, 1),
            "environment": self.environment,
            "items": [r.to_json() for r in self.records],
            "claims": [c.to_json() for c in self.claims],
        }


def _one_line(exc: BaseException) -> str:
    text = f"{type(exc).__name__}: {exc}".strip()
    return text.splitlines()[0] if text else type(exc).__name__


def run_item(
    item: Item,
    quick: bool,
    out: Path,
    data: Path | None,
    use_cache: bool = True,
    advance: Any = None,
) -> ItemRecord:
    """One item: "not built yet" without a function, "no data" without its real data,
    else its cached result for the same input hash or a fresh run (stdout and stderr
    of the run go to the item's ``log.txt``)."""
    params = item.params(quick)
    folder = out / "items" / item.id
    start = time.perf_counter()
    shutil.rmtree(folder, ignore_errors=True)
    if item.run is None:
        return ItemRecord(item, params, "not built yet")
    if item.data and (data is None or not all((data / d).exists() for d in item.data)):
        return ItemRecord(item, params, "no data")
    key = cache.input_key(item, params, data)
    entry = cache.cached_entry(item.id, key)
    if use_cache and (entry / RESULT_FILE).is_file():
        shutil.copytree(entry, folder)
        saved = json.loads((folder / RESULT_FILE).read_text())
        return ItemRecord(
            item,
            params,
            "cached",
            ItemOutput.from_json(saved["output"]),
            key,
            time.perf_counter() - start,
            saved["compute_seconds"],
        )
    partial = folder.with_name(item.id + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    ctx = ItemContext(params, partial, data, advance or (lambda fraction, note="": None))
    with (partial / "log.txt").open("w") as log:
        try:
            with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
                output = item.run(ctx)
        except Exception as exc:  # an item's failure is reported, the others still run
            log.write(traceback.format_exc())
            partial.rename(folder)
            return ItemRecord(
                item, params, "failed", None, key, time.perf_counter() - start, None, _one_line(exc)
            )
    for table in output.tables:
        table.write(partial)
    seconds = time.perf_counter() - start
    result = {"key": key, "params": params, "compute_seconds": seconds, "output": output.to_json()}
    (partial / RESULT_FILE).write_text(json.dumps(result, indent=1, default=str))
    partial.rename(folder)
    status: Status = output.status
    if status == "regenerated":
        cache.store(entry, folder)
    return ItemRecord(item, params, status, output, key, seconds, seconds)


def _cpu_seconds() -> float:
    import resource

    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


class _QueueAdvance:
    """An item's progress callback in a worker process: (item id, fraction, note) onto
    the parent's queue (picklable, unlike a closure over the display)."""

    def __init__(self, queue: Any, item_id: str) -> None:
        self.queue, self.item_id = queue, item_id

    def __call__(self, fraction: float, note: str = "") -> None:
        self.queue.put((self.item_id, fraction, note))


def _run_items(
    chosen: list[Item],
    quick: bool,
    out: Path,
    data: Path | None,
    use_cache: bool,
    jobs: int,
    on_start: Any,
    on_advance: Any,
    on_done: Any,
) -> list[ItemRecord]:
    """Every item, one after the other (``jobs`` 1) or in ``jobs`` worker processes
    (spawned: a fresh interpreter each, no state shared with the display's threads)."""
    if jobs <= 1 or len(chosen) <= 1:
        records = []
        for item in chosen:
            on_start(item.id)
            record = run_item(
                item, quick, out, data, use_cache, lambda f, n="", i=item.id: on_advance(i, f, n)
            )
            on_done(record)
            records.append(record)
        return records
    import multiprocessing
    import queue as queue_module
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    context = multiprocessing.get_context("spawn")
    done: dict[str, ItemRecord] = {}
    with context.Manager() as manager, ProcessPoolExecutor(jobs, mp_context=context) as pool:
        updates = manager.Queue()
        pending = {
            pool.submit(
                run_item, item, quick, out, data, use_cache, _QueueAdvance(updates, item.id)
            )
            for item in chosen
        }
        started: set[str] = set()
        while pending:
            finished, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            while True:
                try:
                    item_id, fraction, note = updates.get_nowait()
                except queue_module.Empty:
                    break
                if item_id not in started:
                    started.add(item_id)
                    on_start(item_id)
                on_advance(item_id, fraction, note)
            for future in finished:
                record = future.result()
                done[record.item.id] = record
                on_done(record)
    return [done[i.id] for i in chosen]


def reproduce(
    out: Path,
    items: list[Item],
    quick: bool = False,
    only: list[str] | None = None,
    use_cache: bool = True,
    progress: bool = True,
    data: Path | None = None,
    jobs: int = 1,
) -> Reproduction:
    """Run the selected items (``jobs`` at a time, in worker processes when more than
    one) with a progress line each, check the claims and write the reports into
    ``out``."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn

    from mavcore.reproduce.render import write_reports

    chosen = select(items, only)
    out.mkdir(parents=True, exist_ok=True)
    start, cpu_start = time.perf_counter(), _cpu_seconds()
    # The commit and the state of the tree are those the items ran from.
    machine = environment()
    # The display writes to the terminal the command started with: the items' own
    # output is redirected to their logs while they run.
    console = Console(file=sys.stdout)
    columns = (
        TextColumn("[bold]{task.fields[item]:<14}"),
        BarColumn(bar_width=24),
        TaskProgressColumn(),
        TimeElapsedColumn(),
        TextColumn("{task.fields[note]}"),
    )
    titles = {i.id: i.title for i in chosen}
    with Progress(
        *columns,
        console=console,
        disable=not progress,
        redirect_stdout=False,
        redirect_stderr=False,
    ) as bar:
        tasks = {
            i.id: bar.add_task(i.id, total=1.0, item=i.id, note="waiting", start=False)
            for i in chosen
        }

        def on_start(item_id: str) -> None:
            bar.start_task(tasks[item_id])
            bar.update(tasks[item_id], note=titles[item_id])

        def on_advance(item_id: str, fraction: float, note: str) -> None:
            completed = min(max(fraction, 0.0), 1.0)
            bar.update(tasks[item_id], completed=completed, note=note or titles[item_id])

        def on_done(record: ItemRecord) -> None:
            task = tasks[record.item.id]
            bar.start_task(task)
            verdict = record.status + (f": {record.error}" if record.error else "")
            bar.update(task, completed=1.0, note=f"{verdict} ({record.seconds:.1f} s)")
            bar.stop_task(task)

        records = _run_items(
            chosen, quick, out, data, use_cache, jobs, on_start, on_advance, on_done
        )
    results = {
        r.item.id: (r.status, None if r.output is None else r.output.values) for r in records
    }
    repro = Reproduction(
        out,
        quick,
        records,
        check_claims(results),
        machine,
        time.perf_counter() - start,
        list(only or []),
        jobs,
        _cpu_seconds() - cpu_start,
    )
    write_reports(out, repro.to_json())
    return repro
