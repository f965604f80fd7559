"""``info`` on a log whose right camera reaches the recorder later than the left.

A recorder logs a message when it arrives, so a camera with more transport latency (USB, a
network hop, a slower driver) has its frames later in the log than the other camera's frames
of the same header stamp. Ingest pairs them all by header stamp; ``info``, which stops after
its first 20 pairs, counted the left frames still waiting for their partners as unpaired and
warned "4 left and 0 right frames had no partner within 20 ms" where ingest pairs every frame.
The log is written by mcap's own writer.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.commands import tpi
from tests.foreign import STEREO, Record, Source, rig_records, write_log

LATENCY_NS = 200_000_000  # 4 frames at 20 Hz


@pytest.fixture(scope="module")
def late_right(demo: Source, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The demonstration with the right camera's messages logged 200 ms after their stamps."""
    records = [
        Record(r.topic, r.msgtype, r.log_ns + (LATENCY_NS if "/right/" in r.topic else 0), r.msg)
        for r in rig_records(demo, STEREO)
    ]
    records.sort(key=lambda r: r.log_ns)
    path = tmp_path_factory.mktemp("latency") / "late_right.mcap"
    return write_log(path, records, "mcap", demo.store)


def test_info_warns_of_no_unpaired_frames_where_ingest_pairs_them_all(
    late_right: Path, tmp_path: Path
) -> None:
    ingested = tpi("ingest", "--json", late_right, "--store", tmp_path / "s.sqlite")
    assert ingested.returncode == 0, ingested.stdout + ingested.stderr
    assert "partner" not in ingested.stdout  # ingest pairs every frame
    ran = tpi("info", "--json", late_right)
    assert ran.returncode == 0, ran.stdout + ran.stderr
    shown = json.loads(ran.stdout)["ingest"]
    assert shown["status"] == "ingested"
    assert shown["pairs_read"] == 20
    assert shown["warnings"] == []


def test_info_still_counts_frames_that_cannot_pair(demo: Source, tmp_path: Path) -> None:
    """A left frame the right camera has moved past is unpaired, prefix read or not."""
    right = [r for r in rig_records(demo, STEREO) if "/right/image" in r.topic]
    gone = right[3].log_ns  # the fourth right frame and its CameraInfo were dropped
    records = [
        r for r in rig_records(demo, STEREO) if not ("/right/" in r.topic and r.log_ns == gone)
    ]
    path = write_log(tmp_path / "dropped.mcap", records, "mcap", demo.store)
    ran = tpi("info", "--json", path)
    assert ran.returncode == 0, ran.stdout + ran.stderr
    assert json.loads(ran.stdout)["ingest"]["warnings"] == [
        "1 left and 0 right frames had no partner within 20 ms"
    ]
