"""What ``tpi-logs info`` does not import: the writing of logs, the option converters' pydantic,
the config parser (no ``--config``), the progress bars and the worker pools (``-X importtime``
lists every module a process imports)."""

from __future__ import annotations

import pytest

from tests.commands import tpi_process

NOT_IMPORTED = (
    "pydantic",  # typer's converters (cli/values.py converts plain options itself)
    "mcap.writer",  # and importlib.metadata with it: tpi_logs.logs imports its names on first use
    "importlib.metadata",
    "tomllib",  # only a --config is parsed
    "rich.progress",  # info draws no bar
    "multiprocessing",  # only ingest of several logs starts workers
    "numba",  # a short log's markers are found by the kernel's numpy twin
    "scipy",
)


@pytest.mark.slow
def test_info_imports_none_of_what_it_does_not_use(short) -> None:
    result = tpi_process("info", short.log, env={"PYTHONPROFILEIMPORTTIME": "1"})
    assert result.returncode == 0, result.stderr[-2000:]
    assert "ingest will succeed" in result.stdout  # the prediction ran: decoding, markers
    loaded = {line.rsplit("|", 1)[-1].strip() for line in result.stderr.splitlines()}
    assert "tpi_logs.ingest.info" in loaded
    heavy = {m for m in loaded if any(m == n or m.startswith(f"{n}.") for n in NOT_IMPORTED)}
    assert not heavy, sorted(heavy)[:8]
