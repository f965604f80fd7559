"""An MCAP cut short anywhere is refused with a reason a user can read.

The log is the committed sample demonstration copied by mcap's own writer with lz4 chunks
(as Foxglove and ``ros2 bag record -s mcap`` can write it), then cut. Where mcap's reader
failed with an exception without words (``EndOfFile()`` when the file ends inside a record)
the line read "corrupt or truncated mcap log ()", and a file shorter than a footer gave
"([Errno 22] Invalid argument)".
"""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.writer import CompressionType

from tests.commands import tpi, tpi_process
from tests.foreign import SAMPLES, mcap_compressed


@pytest.fixture(scope="module")
def lz4_log(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    path = tmp_path_factory.mktemp("lz4") / "lz4.mcap"
    return mcap_compressed(SAMPLES / "exp1_subj01.mcap", path, CompressionType.LZ4).read_bytes()


@pytest.mark.parametrize("keep", [8, 30, -1, -7, -40, 0.5])
def test_a_cut_mcap_is_refused_with_words(lz4_log: bytes, tmp_path: Path, keep: float) -> None:
    size = int(len(lz4_log) * keep) if isinstance(keep, float) else keep % len(lz4_log)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(lz4_log[:size])
    ran = tpi("info", cut)
    assert ran.returncode == 1
    line = ran.stdout.strip().splitlines()[-1] if ran.stdout.strip() else ran.stderr.strip()
    assert "corrupt or truncated mcap log (" in line, ran.stdout + ran.stderr
    assert "()" not in line and "Errno" not in line, line


def test_the_cut_log_is_one_line_from_ingest(lz4_log: bytes, tmp_path: Path) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(lz4_log[:-1])
    ran = tpi_process("ingest", cut, "--store", tmp_path / "s.sqlite")
    assert ran.returncode == 1
    assert "Traceback" not in ran.stderr
    (failed,) = [t for t in ran.stdout.splitlines() if t.startswith("failed:")]
    assert failed.endswith("corrupt or truncated mcap log (the file ends inside a record)")
