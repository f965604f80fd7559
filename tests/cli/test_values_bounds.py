"""The light converter of bounded numeric options (``min``/``max``, clamped or not) against
typer's own (pydantic): the same values, the same clamping, the same errors."""

from __future__ import annotations

from typing import Annotated, Any

import pytest
import typer

from tpi_logs.cli.values import light_values

VALUES = [None, 0, 1, 5, 10, 11, "0", "1", "5", "10", "11", "-3", "2.5", "1e1", "x", "", "inf"]


def _command() -> Any:
    app = typer.Typer()

    @app.command()
    def bounded(
        jobs: Annotated[int | None, typer.Option(min=1)] = None,
        top: Annotated[int, typer.Option(min=1, max=10)] = 3,
        clamped: Annotated[int, typer.Option(min=1, max=10, clamp=True)] = 3,
        ratio: Annotated[float, typer.Option(min=0.5, max=10.0)] = 1.0,
        ratio_clamped: Annotated[float, typer.Option(max=10.0, clamp=True)] = 1.0,
        sizes: Annotated[list[int] | None, typer.Option(min=1, max=10)] = None,
    ) -> None:
        """Options with bounds."""

    @app.command()
    def other() -> None:
        """A second command, so that ``bounded`` is a subcommand as in tpi-logs."""

    return typer.main.get_command(app)


def _outcome(param: Any, ctx: Any, value: Any) -> tuple[str, str]:
    try:
        out = param.process_value(ctx, value)
    except Exception as exc:
        text = exc.format_message() if hasattr(exc, "format_message") else str(exc)
        return type(exc).__name__, text
    return type(out).__name__, repr(out)


@pytest.mark.parametrize("name", ["jobs", "top", "clamped", "ratio", "ratio_clamped", "sizes"])
def test_bounded_options_convert_as_typer_converts(name: str) -> None:
    typer_made = _command()
    light = light_values(_command())
    theirs = next(p for p in typer_made.commands["bounded"].params if p.name == name)
    mine = next(p for p in light.commands["bounded"].params if p.name == name)
    assert getattr(mine, "_runtime_param", None) is not None  # the light converter is installed
    ctx = typer.Context(typer_made)
    multi = mine.multiple or mine.nargs == -1
    for value in VALUES:
        given = (value,) if multi and value is not None else value
        assert _outcome(mine, ctx, given) == _outcome(theirs, ctx, given), (name, value)
