"""The ``mavcore`` command line (typer)."""
