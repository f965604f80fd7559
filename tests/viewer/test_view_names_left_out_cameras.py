"""``view`` says which image topics beside the stereo pair it leaves out.

A record-all bag holds more cameras than the stereo pair (a RealSense's colour and depth
streams beside its infrared pair, a ZED's raw and grey ones). ``view`` shows the pair only and
listed every other topic it skipped, but not these: the colour camera vanished without a word.
The log is written by mcap's own writer: the sample task with a colour camera beside the pair.
"""

from __future__ import annotations

from pathlib import Path

from tests.commands import tpi
from tests.foreign import COMPRESSED, SAMPLES, Record, sample_records, write_log

COLOUR = "/camera/color/image_raw/compressed"


def test_view_names_the_image_topics_it_leaves_out(tmp_path: Path) -> None:
    source = sample_records(SAMPLES / "task_exp1_subj01.mcap")
    extra = [
        Record(COLOUR, COMPRESSED, r.log_ns, r.msg)
        for r in source.records
        if r.topic == "/stereo/left/image_raw/compressed"
    ]
    records = sorted(source.records + extra, key=lambda r: r.log_ns)
    log = write_log(tmp_path / "rig.mcap", records, "mcap", source.store)
    ran = tpi("view", log, "--save", tmp_path / "rig.rrd")
    assert ran.returncode == 0, ran.stdout + ran.stderr
    assert "(left 20 frames, right 20 frames)" in ran.stdout
    assert f"{COLOUR} (an image topic beside the stereo pair; --left/--right choose)" in ran.stdout
