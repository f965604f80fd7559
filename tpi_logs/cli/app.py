"""The ``tpi-logs`` command tree: the typer apps the commands register on, and ``--version``."""

import typer

from tpi_logs import __version__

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


templates_app = typer.Typer(
    help="Inspect and remove stored templates.", no_args_is_help=True, add_completion=False
)
app.add_typer(templates_app, name="templates")
