"""Data commands: ``info``, ``synth``, ``eval``."""

from __future__ import annotations

import typer


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    """Add the data commands to the CLI."""
