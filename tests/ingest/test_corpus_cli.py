"""Every row of the foreign corpus through the commands a user types: ``ingest`` over a folder
of them all, and ``plan --task`` on each row's task log. No Python traceback on any; a log that
cannot be used is one line naming it, and every other one ingests and plans."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests import foreign
from tests.foreign import SAMPLES, Source
from tests.ingest.test_info_predicts import CORPUS
from tpi_logs.ingest.run import INGESTED, ingest_paths

pytestmark = pytest.mark.slow  # whole commands, one per row

TASK = SAMPLES / "task_exp1_subj01.mcap"
REFUSED = {
    "realsense infra mono8": "colour markers need colour images",
    "kalibr without calibration file": "missing calibration",
    "mono8": "colour markers need colour images",
    "zero baseline": "zero baseline",
    "mcap truncated": "truncated",
}
"""Rows refused, and a word of the one line that says why."""


def _truncated(src: Path, dst: Path) -> Path:
    dst.write_bytes(src.read_bytes()[: src.stat().st_size // 2])
    return dst


TASK_LOGS = {
    **CORPUS,
    # the MCAP rows copy a fixed file: their task is the committed task log copied alike
    "mcap without summary": lambda s, p: foreign.mcap_without_summary(TASK, p),
    "mcap ros2idl": lambda s, p: foreign.mcap_ros2idl(TASK, p),
    "mcap truncated": lambda s, p: _truncated(TASK, p),
}


def tpi(*args: object) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(
        [sys.executable, "-m", "tpi_logs", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert "Traceback" not in done.stdout + done.stderr
    return done


def _name(row: str) -> str:
    slug = "".join(c if c.isalnum() else "_" for c in row)
    return slug if row == "zed record-all ros2" else f"{slug}.mcap"


def test_ingest_takes_a_folder_of_the_whole_corpus(demo: Source, tmp_path: Path) -> None:
    folder = tmp_path / "bags"
    folder.mkdir()
    for row, make in CORPUS.items():
        make(demo, folder / _name(row))
    done = tpi("ingest", "--store", tmp_path / "s.db", folder)
    assert done.returncode == 1  # some logs failed
    lines = " ".join(done.stdout.split())
    for row, why in REFUSED.items():
        assert f"{folder / _name(row)}: " in lines and why in lines, row
    ingested = len(CORPUS) - len(REFUSED) - 1  # the task scene is skipped
    assert f"{ingested} ingested" in lines or f"{ingested} new" in lines, done.stdout


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("store") / "templates.db"
    (outcome,) = ingest_paths([SAMPLES / "exp1_subj01.mcap"], path)
    assert outcome.status == INGESTED
    return path


@pytest.mark.parametrize("row", list(TASK_LOGS))
def test_plan_takes_every_row_as_the_task(row: str, task: Source, store: Path, tmp_path) -> None:
    log = TASK_LOGS[row](task, tmp_path / _name(row))
    done = tpi("plan", "--task", log, "--store", store, "--out", tmp_path / "planned.mcap")
    if row in REFUSED:
        assert done.returncode == 1, row
        (line,) = [x for x in (done.stdout + done.stderr).splitlines() if x.strip()]
        assert str(log) in line and REFUSED[row] in line, line
        assert not (tmp_path / "planned.mcap").exists()
    else:
        assert done.returncode == 0, (row, done.stdout, done.stderr)
        assert (tmp_path / "planned.mcap").exists()
