"""The ``tpi-logs`` command line: it parses arguments and calls the library, nothing more."""

from __future__ import annotations

import sys

import typer

from tpi_logs import __version__
from tpi_logs.errors import TpiError

app = typer.Typer(
    name="tpi-logs",
    help="Template path imitation on recorded stereo logs (MCAP, ROS 1 and ROS 2 bags).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"tpi-logs {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Template path imitation on recorded stereo logs (MCAP, ROS 1 and ROS 2 bags)."""


def run() -> None:
    """Console entry point: user errors become one line on stderr and exit code 1."""
    try:
        app()
    except TpiError as exc:
        typer.echo(f"error: {exc}", err=True)
        sys.exit(1)
