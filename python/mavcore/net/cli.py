"""``mavcore serve``: the map server of the distributed map."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Optional

import typer


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    """Add ``mavcore serve`` to the CLI."""

    @app.command("serve")
    def serve(
        map_dir: Path = typer.Option(..., "--map", help="map folder: map.mavmap, status.yaml"),
        listen: Optional[list[str]] = typer.Option(
            None, "--listen", "-l", help="endpoint to listen on, e.g. tcp/127.0.0.1:7447"
        ),
        config: Optional[Path] = typer.Option(
            None, "--config", "-c", help="SLAM options YAML with an optional net: section"
        ),
    ) -> None:
        """The map server (thesis Fig 3.1, the ground station): receives the vehicles'
        keyframes, runs the mapper, saves the map after each batch and publishes it.
        Continues from MAP/map.mavmap when it exists; stops cleanly on SIGTERM/SIGINT."""
        from mavcore.net.config import load_configs
        from mavcore.net.run import serve as run_server

        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
        slam_config, net = load_configs(config, mode="router", listen=listen or None)
        if not net.listen:
            raise typer.BadParameter("give --listen ENDPOINT (or net.listen in --config)")
        server = run_server(map_dir, net, slam_config)
        typer.echo(f"map server stopped; map in {map_dir} ({server.restarts} restarts)")
