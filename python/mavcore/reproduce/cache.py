"""Per-item result cache keyed by an input hash.

The key of an item is the SHA-256 of: the item id and parameters, the mavcore version,
the content of the ``mavcore`` sources the item names (its areas' packages, the shared
modules and the item's own reproduction module), the compiled extension when the item uses it,
and the size and time of every real-data file it reads. A change anywhere else (another
area's code, the README, a commit that touches none of these files) leaves the key alone,
so a re-run recomputes only the items whose inputs changed. The git commit is recorded
in every result and in the report (it is not part of the key: any commit would then
invalidate every item)."""

from __future__ import annotations

import hashlib
import json
import shutil
from functools import cache
from pathlib import Path
from typing import Any

from mavcore.paths import PACKAGE_DIR, cache_dir
from mavcore.reproduce.registry import Item

#: Shared modules every item depends on.
COMMON_SOURCES = (
    "__init__.py",
    "report.py",
    "config.py",
    "camera.py",
    "errors.py",
    "geometry.py",
    "paths.py",
    "reproduce/registry.py",
)


def _module_file(item: Item) -> tuple[str, ...]:
    """The reproduction module of the item's function (chapter2.py, ...)."""
    if item.run is None:
        return ()
    module = item.run.__module__.split(".")
    return ("/".join(module[1:]) + ".py",)


@cache
def _file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def source_digest(names: tuple[str, ...], uses_core: bool) -> str:
    """Hash of the named ``mavcore`` subpackages / modules (their ``.py`` files) and, with
    ``uses_core``, of the compiled ``_core`` extension."""
    h = hashlib.sha256()
    for name in sorted(set(names) | set(COMMON_SOURCES)):
        target = PACKAGE_DIR / name
        files = sorted(target.rglob("*.py")) if target.is_dir() else [target]
        for f in files:
            if f.is_file():
                h.update(f"{f.relative_to(PACKAGE_DIR)}\0{_file_digest(f)}\n".encode())
    if uses_core:
        for f in sorted(PACKAGE_DIR.glob("_core*.so")) + sorted(PACKAGE_DIR.glob("_core*.pyd")):
            h.update(f"{f.name}\0{_file_digest(f)}\n".encode())
    return h.hexdigest()


def data_fingerprint(data: Path | None, folders: tuple[str, ...]) -> list[Any]:
    """Relative path, size and modification time of every file the item's real data has."""
    if data is None:
        return []
    out: list[Any] = []
    for folder in folders:
        root = data / folder
        for f in sorted(root.rglob("*")) if root.is_dir() else []:
            if f.is_file():
                st = f.stat()
                out.append([str(f.relative_to(data)), st.st_size, st.st_mtime_ns])
    return out


def input_key(item: Item, params: dict[str, Any], data: Path | None) -> str:
    """The item's input hash (see the module docstring)."""
    import mavcore

    payload = {
        "item": item.id,
        "params": params,
        "mavcore": mavcore.__version__,
        "sources": source_digest(item.sources + _module_file(item), item.uses_core),
        "data": data_fingerprint(data, item.data),
    }
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def cache_root() -> Path:
    """``<mavcore cache>/reproduce``: one folder per item and key."""
    return cache_dir() / "reproduce"


def cached_entry(item_id: str, key: str) -> Path:
    return cache_root() / item_id / key[:24]


def store(entry: Path, folder: Path) -> None:
    """Copy an item's finished folder into the cache (under a private name first, so
    that an interrupted copy never looks like a result)."""
    partial = entry.with_name(entry.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    shutil.copytree(folder, partial)
    shutil.rmtree(entry, ignore_errors=True)
    partial.rename(entry)


def clear(item_ids: list[str] | None = None) -> None:
    """Forget the cached results (of the given items, or all)."""
    root = cache_root()
    for target in [root] if item_ids is None else [root / i for i in item_ids]:
        shutil.rmtree(target, ignore_errors=True)
