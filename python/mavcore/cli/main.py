"""``mavcore`` command line. Each capability registers its commands here, one line each.

Errors from bad input end the program with a non-zero exit code and a one-line reason.
"""

from __future__ import annotations

import sys

import typer

from mavcore.errors import DataFormatError, one_line_reason

app = typer.Typer(
    name="mavcore",
    help="Vision-based autonomy for micro aerial vehicles (RGB-D SLAM, maps, flow navigation, "
    "visual servoing, visual-inertial fusion).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
scenario_app = typer.Typer(
    help="Simulated scenarios of the thesis (plots and metrics).", no_args_is_help=True
)
app.add_typer(scenario_app, name="scenario")


def _register() -> None:
    # One line per capability; each module defines register(app, scenario_app).
    from mavcore.cli import config_commands, data_commands, demo
    from mavcore.flow import cli as flow_cli
    from mavcore.fusion import cli as fusion_cli
    from mavcore.mapping import cli as mapping_cli
    from mavcore.net import cli as net_cli
    from mavcore.reproduce import cli as reproduce_cli
    from mavcore.servo import cli as servo_cli
    from mavcore.slam import cli as slam_cli
    from mavcore.slam import vehicles as vehicles_cli
    from mavcore.supervisor import cli as supervisor_cli
    from mavcore.synth import cli as synth_cli

    for module in (
        data_commands,
        synth_cli,
        slam_cli,
        vehicles_cli,
        net_cli,
        mapping_cli,
        flow_cli,
        servo_cli,
        fusion_cli,
        supervisor_cli,
        demo,
        reproduce_cli,
        config_commands,
    ):
        module.register(app, scenario_app)


_register()


def main() -> None:
    """Console entry point: usage errors are reported by typer (exit 2); bad input
    ends with a one-line reason naming the file and line (exit 2) instead of a traceback."""
    try:
        app()
    except (DataFormatError, ValueError, FileNotFoundError) as exc:
        typer.secho(f"mavcore: error: {one_line_reason(exc)}", err=True, fg=typer.colors.RED)
        sys.exit(2)
    except KeyboardInterrupt:
        typer.secho("mavcore: interrupted", err=True)
        sys.exit(130)


if __name__ == "__main__":
    main()
