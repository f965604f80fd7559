"""``tpi-logs templates list``, ``show`` and ``rm``: inspect and remove stored templates."""

import sys
from typing import Annotated

import typer

from tpi_logs.cli.app import templates_app
from tpi_logs.cli.options import JsonOption, StoreOption, open_store
from tpi_logs.errors import TpiError


@templates_app.command("list")
def templates_list(
    store: StoreOption = None,
    experiment: Annotated[
        int | None, typer.Option("--experiment", help="Only this experiment.")
    ] = None,
    as_json: JsonOption = False,
) -> None:
    """List the stored templates as a table."""
    from tpi_logs.store_console import print_templates

    with open_store(store) as opened:
        summaries = opened.summaries(experiment)
    print_templates(summaries, opened.path, typer.echo, as_json=as_json)


@templates_app.command("show")
def templates_show(
    template_id: Annotated[str, typer.Argument(metavar="ID", help="Id or hash prefix.")],
    store: StoreOption = None,
    as_json: JsonOption = False,
) -> None:
    """Show one template: provenance, labels, calibration, path and feature counts by role."""
    from tpi_logs.store import template_details
    from tpi_logs.store_console import print_details

    with open_store(store) as opened:
        details = template_details(opened.get(template_id))
    print_details(details, typer.echo, as_json=as_json)


@templates_app.command("rm")
def templates_rm(
    template_ids: Annotated[
        list[str] | None,
        typer.Argument(
            metavar="ID...", help="Exact ids, or at least 6 characters of each.", show_default=False
        ),
    ] = None,
    store: StoreOption = None,
    every: Annotated[bool, typer.Option("--all", help="Remove every template.")] = False,
    yes: Annotated[
        bool, typer.Option("--yes", "-y", help="Remove several without asking.")
    ] = False,
) -> None:
    """Remove templates from the store (all or none) and print what was removed.

    Removing more than one asks first, unless --yes; without a terminal to ask, --yes is needed.
    """
    from tpi_logs.store_console import removed_line

    ids = list(template_ids or [])
    if every == bool(ids):
        raise TpiError("templates rm: give template ids, or --all (not both)")
    with open_store(store) as opened:
        if every:
            ids = [s.id for s in opened.summaries()]
            if not ids:
                typer.echo(f"{opened.path}: no templates to remove")
                return
        if len(ids) > 1 and not yes:
            what = f"all {len(ids)} templates" if every else f"{len(ids)} templates"
            if not sys.stdin.isatty():
                raise TpiError(f"templates rm: removing {what} needs --yes (no terminal to ask on)")
            if not typer.confirm(f"remove {what} from {opened.path}?", default=False):
                raise TpiError("templates rm: nothing removed")
        removed = opened.remove_many(ids)
    for summary in removed:
        typer.echo(removed_line(summary))
