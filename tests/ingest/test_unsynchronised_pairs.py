"""Two cameras that are not synchronised, further apart than the pairing tolerance.

Two USB cameras run on their own: the right one's frames come some fixed time after the left
one's, anywhere up to half a frame period. Beyond 0.4 periods (20 ms at 20 Hz, 13 ms at 30 Hz)
no frame pairs, and ingest said only "no stereo frame pairs within 20 ms (62 left and 62 right
frames unpaired)", not how far apart the cameras are nor what to pass. The log is written by
mcap's own writer: the sample demonstration's right camera 22 ms late (stamps and log times).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.commands import tpi
from tests.foreign import lagged, write_log
from tests.ingest.conftest import Short


@pytest.fixture(scope="module")
def late(short: Short, tmp_path_factory: pytest.TempPathFactory) -> Path:
    records = lagged(short.source, "right", 22_000_000)
    path = tmp_path_factory.mktemp("unsynchronised") / "late_right.mcap"
    return write_log(path, records, "mcap", short.source.store)


def test_the_refusal_says_how_far_apart_the_cameras_are_and_what_to_pass(
    late: Path, tmp_path: Path
) -> None:
    ran = tpi("ingest", late, "--store", tmp_path / "s.sqlite")
    assert ran.returncode == 1
    (failed,) = [line for line in ran.stdout.splitlines() if line.startswith("failed:")]
    assert "no stereo frame pairs within 20 ms" in failed
    assert "the right camera's frames come 22 ms after the left's" in failed
    assert "--pair-tolerance-ms 23" in failed


def test_the_tolerance_it_names_pairs_the_frames(late: Path, tmp_path: Path) -> None:
    ran = tpi("ingest", late, "--store", tmp_path / "s.sqlite", "--pair-tolerance-ms", "23")
    assert ran.returncode == 0, ran.stdout + ran.stderr
    assert "1 ingested" in ran.stdout
    assert "partner" not in ran.stdout
