"""Time as real rigs record it: a lagging right camera, broken header stamps, 15-60 Hz cameras.

Each log is a sample-world log rewritten by ``tests/foreign.py`` (mcap's writer, rosbags'
messages): the sample demonstration's first 30 frames (``short``), or a native render for
another frame rate. Ingest must give the template of the log it was rewritten from to 0.01 px
(a 15 or 60 Hz camera: the sample world renders the motion natively at that rate first), and
``plan`` must take the task log rewritten the same way (the task scene's first 10 frames,
``short_task``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.foreign import (
    ZED,
    Source,
    build,
    dropped,
    header_stamps,
    lagged,
    own_clock,
    resampled,
    write_log,
)
from tests.ingest.conftest import Short, accuracy, deviation
from tpi_logs.ingest.build import read_log, template_of
from tpi_logs.ingest.pairing import PERIOD_FRACTION
from tpi_logs.planning.run import run_plan

MS = 1_000_000
STAMPS_NOTE = "header stamps unusable: frames timed by log time"


ROWS = {
    "right camera 8 ms late": lambda s: lagged(s, "right", 8 * MS),
    "header stamps zero": lambda s: header_stamps(s, "zero"),
    "header stamps constant": lambda s: header_stamps(s, "constant"),
    "header stamps going backwards": lambda s: header_stamps(s, "backwards"),
    # 1 s ahead: less than the short demonstration's 1.5 s, so a third of its frames still pair
    # by header stamp (as 2 s of the whole 3.1 s), none of the task's 0.5 s
    "header stamps of the right on a clock of its own": lambda s: own_clock(s, "right", 10**9),
    "header stamps of the right since boot": lambda s: own_clock(s, "right", -1_699 * 10**15),
}


@pytest.mark.parametrize("row", list(ROWS))
def test_same_template_as_the_sample(row: str, short: Short, tmp_path: Path) -> None:
    """Every row holds at any length ("going backwards" steps back after 20 frames of each
    side, 10 before the short demonstration ends)."""
    source, original = short.source, short.template
    path = write_log(tmp_path / "log.mcap", ROWS[row](source), "mcap", source.store)
    reading = read_log(path)
    template, warnings = template_of(reading)
    np.testing.assert_array_equal(template.stamps, original.stamps)
    for camera, pixels in original.paths.items():
        np.testing.assert_allclose(template.paths[camera], pixels, atol=0.01, rtol=0)
    np.testing.assert_allclose(template.path_3d, original.path_3d, atol=1e-5, rtol=0)
    labels = [w.label for w in warnings]
    assert (STAMPS_NOTE in labels) == row.startswith("header stamps")  # said, never silent
    assert "frames without a stereo partner" not in labels
    # the tolerance came from the 20 Hz frame period, not from a fixed 5 ms
    assert reading.observations.tolerance_ns == round(PERIOD_FRACTION * 50 * MS)


@pytest.mark.parametrize("row", list(ROWS))
def test_plan_takes_the_task_log(row: str, short_task, store: Path, tmp_path: Path) -> None:
    task = short_task
    path = write_log(tmp_path / "task.mcap", ROWS[row](task), "mcap", task.store)
    run = run_plan(path, store)
    assert run.out_path.exists()
    assert np.all(np.diff(run.plan.stamps) > 0)  # not every pose on one stamp


def _at_common_stamps(template, original):
    common, mine, theirs = np.intersect1d(template.stamps, original.stamps, return_indices=True)
    return common, mine, theirs


def test_zero_stamps_with_a_dropped_frame_do_not_shift_the_pairs(short: Short, tmp_path):
    """Paired by position (all stamps 0), one dropped right frame shifted every later pair by a
    frame (67 mm off); paired by log time, only the dropped frame's pair is missing (measured
    0.9 mm at most off the template without the drop, frame 20 of 30 as frame 30 of 62)."""
    original = short.template
    records = dropped(header_stamps(short.source, "zero"), "right", 20)
    path = write_log(tmp_path / "log.mcap", records, "mcap", short.source.store)
    template, warnings = template_of(read_log(path))
    assert len(template.stamps) == len(original.stamps) - 1
    assert original.stamps[20] not in template.stamps
    _, mine, theirs = _at_common_stamps(template, original)
    assert len(mine) == len(template.stamps)
    off = np.linalg.norm(template.path_3d[mine] - original.path_3d[theirs], axis=-1)
    assert off.max() < 0.002  # metres: smoothing over one missing frame, not a shifted pair
    gap = {w.label: w.count for w in warnings}["frames without a stereo partner"]
    assert gap == 1


SECONDS = {15: None, 60: 1.5}
"""How much of the motion each rate renders: 15 Hz the whole of it (3.1 s, against the whole
20 Hz sample), 60 Hz its first 1.5 s (the rest and most of the reach; half the render and
reading of the whole), against the sample's first 1.5 s (``short``: the frames a native 20 Hz
render of those seconds has, its template to 7e-15 px)."""


@pytest.mark.parametrize("rate", [15, 60])  # fewer frames than the sample's 20 Hz, and more
def test_frame_rates_of_real_cameras(
    rate: int, native, short, short_task, sample_logs, original, store, tmp_path
) -> None:
    """The sample's motion rendered natively at ``rate`` Hz (``tpi-logs sample --rate``; for
    ``SECONDS``) and rewritten as a ZED records it: the native log's template to 0.01 px
    (measured 7e-15), its frame period measured and the pairing tolerance a fraction of it; the
    motion lasts as long as at 20 Hz, and the template is as near the ground truth as the 20 Hz
    sample's over the same seconds (median px within 0.03: measured 0.087 px at 15 Hz against
    0.069 over 3.1 s, 0.067 at 60 Hz against 0.079 over 1.5 s (0.053 over 3.1 s), with fewer or
    more frames under the 0.15 s smoothing kernel). The task, a scene at rest, is the sample's
    resampled to ``rate`` Hz (``foreign.resampled``: its frames repeated or dropped on the new
    clock) and rewritten the same way: ``plan`` takes it."""
    rendered = native(rate_hz=rate, seconds=SECONDS[rate])
    at_20 = original if SECONDS[rate] is None else short.template  # the same seconds at 20 Hz
    expected = rendered.template
    reading = read_log(build(tmp_path / "zed.mcap", rendered.source, ZED))
    template, warnings = template_of(reading)
    assert "frames without a stereo partner" not in [w.label for w in warnings]
    period = reading.observations.period_ns
    assert period is not None and abs(period - 1e9 / rate) < 1000
    assert reading.observations.tolerance_ns == round(PERIOD_FRACTION * period)
    np.testing.assert_array_equal(template.stamps, expected.stamps)
    assert deviation(template, expected) <= 0.01
    assert template.stamps[-1] - template.stamps[0] == pytest.approx(
        at_20.stamps[-1] - at_20.stamps[0], abs=1e9 / min(rate, 20)
    )
    truth_20 = accuracy(at_20, sample_logs.log(1, 1), frames=len(at_20.stamps))
    assert accuracy(expected, rendered.log).median_px <= truth_20.median_px + 0.03
    at_rate = Source(resampled(short_task, rate), short_task.store)
    assert run_plan(build(tmp_path / "task.mcap", at_rate, ZED), store).out_path.exists()


def test_pair_tolerance_is_settable_on_the_command_line(short: Short, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from tpi_logs.cli import app

    demo = short.source
    path = write_log(tmp_path / "lag.mcap", lagged(demo, "right", 8 * MS), "mcap", demo.store)
    runner = CliRunner()
    strict = runner.invoke(app, ["info", str(path), "--pair-tolerance-ms", "5"])
    assert strict.exit_code == 1 and "no stereo frame pairs within 5 ms" in strict.output
    loose = runner.invoke(app, ["info", str(path), "--pair-tolerance-ms", "9"])
    assert loose.exit_code == 0 and "within 9 ms" in loose.output
    store = tmp_path / "store.db"
    args = ["ingest", str(path), "--store", str(store), "--pair-tolerance-ms", "9"]
    done = runner.invoke(app, args)
    assert done.exit_code == 0, done.output


def test_pair_tolerance_reaches_plan_and_view(short_task, store: Path, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from tests.viewer.viewer_samples import read_rrd
    from tpi_logs.cli import app

    task = short_task
    path = write_log(tmp_path / "lag.mcap", lagged(task, "right", 8 * MS), "mcap", task.store)
    runner = CliRunner()
    plan = ["plan", "--task", str(path), "--store", str(store), "--force"]
    strict = runner.invoke(app, [*plan, "--pair-tolerance-ms", "5"])
    assert "no stereo frame pairs within 5 ms" in str(strict.exception)  # the CLI's one line
    assert runner.invoke(app, [*plan, "--pair-tolerance-ms", "9"]).exit_code == 0
    frames = {}
    for ms in ("5", "9"):
        rrd = tmp_path / f"view{ms}.rrd"
        args = ["view", str(path), "--save", str(rrd), "--pair-tolerance-ms", ms]
        shown = runner.invoke(app, args)
        assert shown.exit_code == 0, shown.output
        frames[ms] = sorted(read_rrd(rrd).entities["/world/rig/right/image"].times["frame"])
    assert frames["9"] == list(range(10))  # the right images share the left's frames
    assert frames["5"] == list(range(1, 20, 2))  # 8 ms > 5 ms: each opens a frame of its own
