"""``view`` of logs whose cameras are not in step: a right camera 8 ms late, header stamps never
set with a dropped frame. Both cameras' images share their frame index, as in ingest."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.foreign import SAMPLES, dropped, header_stamps, lagged, sample_records, write_log
from tests.viewer.viewer_samples import read_rrd
from tpi_logs.viewer import blueprint, save_rrd
from tpi_logs.viewer.frames import FrameClock
from tpi_logs.viewer.scene import log_scene_log

MS = 1_000_000


@pytest.fixture(scope="module")
def source():
    return sample_records(SAMPLES / "task_exp1_subj01.mcap")


def frames_of(log: Path, out: Path) -> dict[str, list[int]]:
    rrd = save_rrd(out, lambda rec: (log_scene_log(rec, log), blueprint())[1])
    entities = read_rrd(rrd).entities
    names = ("/world/rig/left/image", "/world/rig/right/image", "/world/markers/hand")
    return {n: sorted(entities[n].times["frame"]) for n in names}


def test_a_right_camera_8_ms_late_shares_the_left_frames(source, tmp_path: Path) -> None:
    log = write_log(tmp_path / "lag.mcap", lagged(source, "right", 8 * MS), "mcap", source.store)
    frames = frames_of(log, tmp_path / "lag.rrd")
    assert frames == {name: list(range(20)) for name in frames}


def test_zero_stamps_and_a_dropped_frame_do_not_shift_the_right_camera(source, tmp_path):
    records = dropped(header_stamps(source, "zero"), "right", 10)
    log = write_log(tmp_path / "zero.mcap", records, "mcap", source.store)
    frames = frames_of(log, tmp_path / "zero.rrd")
    assert frames["/world/rig/left/image"] == list(range(20))
    expected = [i for i in range(20) if i != 10]
    assert frames["/world/rig/right/image"] == expected
    assert frames["/world/markers/hand"] == expected  # triangulated from true pairs only


def test_frame_clock_measures_its_tolerance_from_the_frame_period() -> None:
    clock = FrameClock()
    assert [clock.frame(t, opens=True, source=s) for t, s in [(0, "l"), (8, "r")]] == [0, 0]
    assert clock.frame(50, opens=True, source="l") == 1  # "l" is in frame 0: a new frame
    assert clock.frame(58, opens=True, source="r") == 1
    assert clock.tolerance == 20  # 0.4 x 50
    assert clock.frame(100, opens=True, source="l") == 2
    assert clock.frame(150, opens=True, source="l") == 3  # "r" dropped its frame at 100
    assert clock.frame(158, opens=True, source="r") == 3
    assert clock.frame(200, opens=True, source="l") == 4
    assert clock.frame(225, opens=True, source="r") == 5  # 25 > 20 from frame 4: a frame of its own
