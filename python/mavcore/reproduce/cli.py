"""``mavcore reproduce``: every thesis table and figure regenerated, its claims checked,
one report to read in a browser."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from mavcore.cli.options import no_progress_option, out_option


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    @app.command("reproduce")
    def reproduce_command(
        out: Path = out_option(Path("out/reproduce"), "index.html, report.md, claims, items/"),
        quick: bool = typer.Option(
            False, "--quick", help="short runs, few Monte-Carlo repetitions (CI; a few minutes)"
        ),
        only: Optional[str] = typer.Option(
            None,
            "--only",
            help="comma-separated areas: flow, servo, slam, mapping, planning, fusion",
        ),
        no_cache: bool = typer.Option(
            False, "--no-cache", help="recompute every item (the cache is refreshed)"
        ),
        screenshot: bool = typer.Option(
            True,
            "--screenshot/--no-screenshot",
            help="open index.html in headless chromium (when installed): check that every "
            "figure loads, save screenshot.png",
        ),
        jobs: int = typer.Option(
            2, "--jobs", "-j", min=1, help="items run at a time (worker processes)"
        ),
        no_progress: bool = no_progress_option(),
    ) -> None:
        """Regenerate the thesis' tables and figures (Figs 2.5, 2.8-2.12, 2.16-2.18,
        Tables 3.1-3.3, 3.5, 3.6, 4.1-4.4, Figs 4.3-4.7, and the real-data counterparts
        where MAVCORE_DATA has the data), check the thesis' claims and write DIR/index.html,
        DIR/report.md, DIR/claims.yaml and DIR/claims.md. Items are cached by input hash."""
        from rich.console import Console

        from mavcore.paths import shared_data_dir
        from mavcore.report import TableData
        from mavcore.reproduce import browser
        from mavcore.reproduce.items import ITEMS
        from mavcore.reproduce.render import claims_table
        from mavcore.reproduce.runner import reproduce

        areas = [a.strip() for a in only.split(",") if a.strip()] if only else None
        repro = reproduce(
            out,
            ITEMS,
            quick=quick,
            only=areas,
            use_cache=not no_cache,
            progress=not no_progress,
            data=shared_data_dir(),
            jobs=jobs,
        )
        console = Console()
        rows = [
            [r.item.id, ", ".join(r.item.covers), r.status + (f": {r.error}" if r.error else "")]
            + [f"{r.seconds:.1f}"]
            for r in repro.records
        ]
        console.print(TableData("items", "items", ["item", "covers", "status", "s"], rows).rich())
        console.print(claims_table([c.to_json() for c in repro.claims]).rich())
        if screenshot and browser.find_browser() is not None:
            check = browser.render(out / "index.html", out / "screenshot.png")
            console.print(
                f"browser: {check.images_loaded}/{check.images_total} figures loaded, "
                f"{check.claim_rows} claim rows rendered; screenshot {check.screenshot}"
            )
        mode = "quick" if quick else "full"
        console.print(
            f"{mode} reproduction: {repro.seconds:.1f} s wall ({jobs} job(s)); "
            f"report {out / 'index.html'}"
        )
