"""rerun's own MCAP importer (the `rerun` binary of rerun-sdk) reads our files; what it decodes."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from tests.logs.log_entries import Entry
from tpi_logs.logs import LogFormat, LogWriter

pytestmark = pytest.mark.slow  # end-to-end: whole commands

RERUN = shutil.which("rerun")


@pytest.mark.skipif(RERUN is None, reason="the rerun binary of rerun-sdk is not on PATH")
def test_rerun_imports_every_topic(tmp_path: Path, entries: list[Entry]) -> None:
    path = tmp_path / "log.mcap"
    with LogWriter(path, LogFormat.MCAP) as writer:
        for e in entries:
            writer.write(e.topic, e.msgtype, e.message, e.stamp_ns)
    rrd = tmp_path / "log.rrd"
    run = [RERUN, "mcap", "convert", str(path), "-o", str(rrd)]
    subprocess.run(run, check=True, capture_output=True, timeout=120)
    printed = subprocess.run(
        [RERUN, "rrd", "print", str(rrd)], check=True, capture_output=True, text=True, timeout=120
    ).stdout
    columns = {
        line.split(" - ")[1].strip(): line.split("data columns: ")[1]
        for line in printed.splitlines()
        if " - data columns: " in line and "McapChannel" not in line
    }
    assert "Image:buffer" in columns["/stereo/left/image_raw"]
    assert "EncodedImage:blob" in columns["/stereo/left/image_raw/compressed"]
    assert "Pinhole:image_from_camera" in columns["/stereo/left/camera_info"]
    assert "InstancePoses3D" in columns["/tpi/plan/pose"]
    assert "tpi_msgs.msg.DemoInfo:message" in columns["/tpi/demo_info"]
    assert "foxglove_msgs.msg.ImageAnnotations:message" in columns["/tpi/plan/left/overlay"]
    assert "tpi_labels" in columns["/__mcap_metadata"]
    assert {e.topic for e in entries} <= set(columns)
