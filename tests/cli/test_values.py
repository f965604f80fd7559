"""The light option converter against typer's own (pydantic): the same values, the same errors."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import typer

from tpi_logs.cli import app
from tpi_logs.cli.values import light_values

SAMPLES: dict[str, list[Any]] = {
    "str": ["", "auto", " x ", "dp", "ünï"],
    "bool": [True, False, "true", "0", "maybe"],
    "int": [0, 3, "3", "-2", "+3", "007", " 4", "3.0", "1_000", "x", "", "99999999999999999999"],
    "float": [2.0, "2", "2.5", "-0.5", "1e3", "1E-2", ".5", "5.", "inf", "nan", "x", "", "1e400"],
    "Path": ["", "a.mcap", "dir/", "~/x", "-"],
}


def _params(command: Any, path: str = "") -> dict[tuple[str, str], Any]:
    """(command path, parameter name) → parameter, of the command and its subcommands."""
    out = {(path, p.name): p for p in command.params}
    for name, sub in getattr(command, "commands", {}).items():
        out.update(_params(sub, f"{path} {name}".strip()))
    return out


def _outcome(param: Any, ctx: Any, value: Any) -> tuple[str, str]:
    """What converting ``value`` gives: the value's type and repr, or the error and message."""
    try:
        out = param.process_value(ctx, value)
    except Exception as exc:  # the error typer would print
        text = exc.format_message() if hasattr(exc, "format_message") else str(exc)
        return type(exc).__name__, text
    return type(out).__name__, repr(out)


def test_every_plain_option_converts_as_typer_converts(tmp_path: Path) -> None:
    unreadable = tmp_path / "locked"
    unreadable.write_text("")
    unreadable.chmod(0)
    root = typer.main.get_command(app)  # ~9 ms to build: once, not once per option
    typer_made = _params(root)
    light = _params(light_values(typer.main.get_command(app)))
    assert typer_made.keys() == light.keys()
    compared = 0
    for key, param in light.items():
        descriptor = param.type_descriptor
        kind = getattr(descriptor.annotation, "__args__", (descriptor.annotation,))[0]
        samples = SAMPLES.get(getattr(kind, "__name__", ""), [])
        if kind is Path and os.geteuid() != 0:  # root reads anything
            samples = [*samples, str(unreadable)]
        multi = param.multiple or param.nargs == -1
        ctx = typer.Context(root)
        for value in [None, *samples]:
            given = (value,) if multi and value is not None else value
            mine = _outcome(param, ctx, given)
            theirs = _outcome(typer_made[key], ctx, given)
            assert mine == theirs, (key, value)
            compared += 1
    assert compared > 200
