"""Every row of the foreign corpus through the commands a user types: ``plan --task`` on each
row's task log (the task scene's first 10 frames, ``short_task``, rewritten as the row says). No
Python traceback on any; a log that cannot be used is one line naming it, and every other one
plans."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests import foreign
from tests.commands import tpi
from tests.foreign import SAMPLES, Source
from tests.ingest.test_info_predicts import CORPUS, RigRow, log_name

pytestmark = pytest.mark.slow  # whole commands, one per row

TASK = SAMPLES / "task_exp1_subj01.mcap"
REFUSED = {
    "realsense infra mono8": "colour markers need colour images",
    "kalibr without calibration file": "missing calibration",
    "mono8": "colour markers need colour images",
    "zero baseline": "zero baseline",
    "wrong-signed baseline": "wrong-signed baseline",
    "mcap truncated": "truncated",
}
"""Rows refused, and a word of the one line that says why."""
PLAN_REFUSED = {
    **REFUSED,
    "zed 640x480": "the template's left camera is 320x240, the task's 640x480",
}
"""What ``plan`` refuses with a store of the 320x240 sample's template (the 640x480 task plans
from a 640x480 template: ``test_rigs``)."""


def _truncated(src: Path, dst: Path) -> Path:
    dst.write_bytes(src.read_bytes()[: src.stat().st_size // 2])
    return dst


TASK_LOGS = {
    **CORPUS,
    # the MCAP rows copy a fixed file: their task is the committed task log copied alike
    "mcap without summary": lambda s, p: foreign.mcap_without_summary(TASK, p),
    "mcap ros2idl": lambda s, p: foreign.mcap_ros2idl(TASK, p),
    "mcap truncated": lambda s, p: _truncated(TASK, p),
    # the task as a ROS 1 bag (rosbags' writer) copied into a ros1-profile MCAP, as the
    # demonstration's row copies the committed bag
    "mcap ros1": lambda s, p: foreign.mcap_ros1(
        foreign.write_log(p.with_suffix(".bag"), s.records, "ros1", s.store), p
    ),
    "header stamps zero, a dropped frame": lambda s, p: foreign.write_log(
        p, foreign.dropped(foreign.header_stamps(s, "zero"), "right", 5), "mcap", s.store
    ),  # of the short task's 10 frames
}


@pytest.mark.parametrize("row", list(TASK_LOGS))
def test_plan_takes_every_row_as_the_task(
    row: str, short_task: Source, store: Path, rig_log, tmp_path
) -> None:
    make = TASK_LOGS[row]
    if isinstance(make, RigRow):  # written once per run (``rig_log``)
        log = rig_log(make.rig, make.fmt, task=True)
    else:
        log = make(short_task, tmp_path / log_name(row))
    out = tmp_path / ("planned" + (log.suffix if log.is_file() else ""))  # the task's format
    done = tpi("plan", "--task", log, "--store", store, "--out", out)
    if row in PLAN_REFUSED:
        assert done.returncode == 1, row
        (line,) = [x for x in (done.stdout + done.stderr).splitlines() if x.strip()]
        assert PLAN_REFUSED[row] in line, line
        assert str(log) in line, line  # the one line names the file
        assert not out.exists()
    else:
        assert done.returncode == 0, (row, done.stdout, done.stderr)
        assert out.exists()
