"""``mavcore config dump AREA``: the documented defaults of a configuration as YAML, the
file that ``--config`` reads (environment overrides, ``MAVCORE_<AREA>__FIELD``, applied)."""

from __future__ import annotations

import importlib

import typer

#: Area name -> the configuration model its command reads (``module:Class``).
AREAS: dict[str, str] = {
    "slam": "mavcore.slam.config:SlamConfig",
    "map": "mavcore.mapping.config:MappingConfig",
    "merge": "mavcore.slam.merge_options:MergeConfig",
    "features": "mavcore.features:CornerOptions",
    "servo-tracker": "mavcore.servo.tracker:TrackerOptions",
    "servo": "mavcore.servo.scenarios:ServoScenarioConfig",
    "corridor": "mavcore.flow.corridor:CorridorConfig",
    "fusion": "mavcore.fusion.scenario:FusionScenarioConfig",
    "synth": "mavcore.synth.sequence:SynthConfig",
}

config_app = typer.Typer(help="Configuration files: documented defaults.", no_args_is_help=True)


def config_class(area: str) -> type:
    if area not in AREAS:
        raise typer.BadParameter(f"AREA must be one of {', '.join(AREAS)}, got {area!r}")
    module, name = AREAS[area].split(":")
    return getattr(importlib.import_module(module), name)


@config_app.command("dump")
def dump(
    area: str = typer.Argument(..., help=f"one of: {', '.join(AREAS)}"),
) -> None:
    """Print every field of AREA's configuration with its description and default, as
    the YAML file ``--config`` reads."""
    from mavcore.config import documented_yaml

    cls = config_class(area)
    config = cls.load() if hasattr(cls, "load") else cls()
    typer.echo(f"# mavcore {area} configuration ({cls.__module__}.{cls.__name__})")
    typer.echo(documented_yaml(config), nl=False)


def register(app: typer.Typer, scenario_app: typer.Typer) -> None:
    """Add ``mavcore config`` to the CLI."""
    app.add_typer(config_app, name="config")
