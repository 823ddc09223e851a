"""The options every command shares, declared once so that they read the same
everywhere: ``--out/-o`` (the output folder) and ``--no-progress``."""

from __future__ import annotations

from typing import Any

import typer


def out_option(default: Any, what: str = "") -> Any:
    """``--out/-o DIR``: the output folder (default a Path, None, or ``...`` for a required
    option; ``what``: what is written there)."""
    detail = f" ({what})" if what else ""
    return typer.Option(default, "--out", "-o", help=f"Output folder{detail}.")


def no_progress_option() -> Any:
    """``--no-progress``: no progress bars (logs, CI)."""
    return typer.Option(False, "--no-progress", help="No progress bars.")
