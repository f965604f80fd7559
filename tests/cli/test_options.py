"""The options that several commands share are one declaration: same names, help and checks."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import typer

from tpi_logs.cli import app
from tpi_logs.cli.options import SELECTION, log_selection
from tpi_logs.errors import InvalidArgumentError
from tpi_logs.ingest.config import IngestConfig

READERS = ("info", "ingest", "plan", "view")
"""The commands that read a log and so choose its topics."""


def _commands() -> dict[str, Any]:
    """The click commands typer builds (typer vendors click: duck-typed here)."""
    return dict(typer.main.get_command(app).commands)  # type: ignore[attr-defined]


def _options(command: Any) -> dict[str, tuple[str | None, object]]:
    """A command's options: first name → (help, default)."""
    return {
        p.opts[0]: (p.help, p.default) for p in command.params if p.param_type_name == "option"
    }


def test_every_log_reading_command_takes_the_same_selection_options() -> None:
    commands = _commands()
    names = ["--" + name.replace("_", "-") for name, _, _ in SELECTION]
    assert names == [
        "--left", "--right", "--side-by-side", "--config", "--calibration", "--markers",
        "--pair-tolerance-ms",
    ]  # fmt: skip
    first = _options(commands[READERS[0]])
    for name in READERS:
        options = _options(commands[name])
        for option in names:
            assert option in options, f"{name} lacks {option}"
            assert options[option] == first[option], f"{name} {option} differs"
    for other in set(commands) - set(READERS) - {"templates"}:  # and only those
        assert "--left" not in _options(commands[other]), other


def test_the_command_gets_them_parsed_into_one_config(tmp_path: Path) -> None:
    got: list[IngestConfig] = []

    @log_selection
    def command(log: Path, *, selection: IngestConfig) -> None:
        got.append(selection)

    command(tmp_path, left="/a/image", right="/b/image", config=None, calibration=None,
            markers="images", pair_tolerance_ms=8.0)  # fmt: skip
    assert len(got) == 1 and isinstance(got[0], IngestConfig)
    assert got[0] != IngestConfig()  # the options reached it
    with pytest.raises(InvalidArgumentError, match="marker_source"):
        command(tmp_path, left=None, right=None, config=None, calibration=None,
                markers="bogus", pair_tolerance_ms=None)  # fmt: skip
