"""``info`` predicts ingest: over the whole foreign corpus, its verdict is what ingest then does.

The corpus is a demonstration rewritten every way ``tests/foreign.py`` knows (rigs, encodings,
calibration, stamps, frame rates, MCAP variants), plus a task scene and a truncated file; some
ingest, some are refused. For each, ``predict`` (first frames) and ``ingest_log`` (all of them)
must agree on success, skip or failure, and a failure must carry ingest's own words.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import pytest

from tests import foreign
from tests.foreign import SAMPLES, Source, build, write_log
from tests.ingest.conftest import Short
from tpi_logs.errors import LogError
from tpi_logs.ingest.info import describe, predict
from tpi_logs.ingest.run import FAILED, INGESTED, PRESENT, SKIPPED, ingest_log
from tpi_logs.store import TemplateStore

MS = 1_000_000
DEMO = SAMPLES / "exp1_subj01.mcap"


@dataclass(frozen=True)
class RigRow:
    """A row that is the source rewritten for ``rig`` (``foreign.build``): the tests take it
    from ``rig_log``, written once per run for every test that reads it."""

    rig: foreign.Rig
    fmt: str = "mcap"

    def __call__(self, source: Source, path: Path) -> Path:
        return build(path, source, self.rig, self.fmt)


def _rig(rig: foreign.Rig, fmt: str = "mcap") -> RigRow:
    return RigRow(rig, fmt)


def _records(make: Callable[[Source], list]) -> Callable[[Source, Path], Path]:
    return lambda source, path: write_log(path, make(source), "mcap", source.store)


def log_name(row: str) -> str:
    """A file (or bag folder) name for the corpus row ``row``."""
    slug = "".join(c if c.isalnum() else "_" for c in row)
    if row.endswith("ros1 bag"):
        return f"{slug}.bag"
    return slug if row.endswith(("ros2", "ros2 mcap bag")) else f"{slug}.mcap"


def _truncated(source: Source, path: Path) -> Path:
    data = DEMO.read_bytes()
    path.write_bytes(data[: len(data) * 3 // 4])
    return path


CORPUS: dict[str, Callable[[Source, Path], Path]] = {
    "zed bgra8": _rig(foreign.ZED),
    "zed record-all ros2": _rig(foreign.ZED_RECORD_ALL, "ros2"),
    "zed 640x480": _rig(replace(foreign.ZED, scale=2)),
    "realsense infra mono8": _rig(foreign.REALSENSE),
    "kalibr without calibration file": _rig(foreign.KALIBR),
    "rgba8": _rig(foreign.STEREO.with_encoding("rgba8")),
    "bayer_rggb8": _rig(foreign.STEREO.with_encoding("bayer_rggb8")),
    "mono8": _rig(foreign.STEREO.with_encoding("mono8")),
    "camera info once": _rig(replace(foreign.STEREO, info="once")),
    "zero baseline": _rig(replace(foreign.STEREO, baseline=0.0)),
    "wrong-signed baseline": _rig(replace(foreign.STEREO, baseline=-1.0)),
    "zed ros1 bag": _rig(foreign.ZED, "ros1"),
    "zed mcap ros1": _rig(foreign.ZED, "mcap-ros1"),
    "zed ros2 mcap bag": _rig(foreign.ZED, "ros2-mcap"),
    "right 8 ms late": _records(lambda s: foreign.lagged(s, "right", 8 * MS)),
    "header stamps zero": _records(lambda s: foreign.header_stamps(s, "zero")),
    "header stamps zero, a dropped frame": _records(
        lambda s: foreign.dropped(foreign.header_stamps(s, "zero"), "right", 25)
    ),  # after the 20 pairs info reads
    "header stamps constant": _records(lambda s: foreign.header_stamps(s, "constant")),
    "header stamps backwards": _records(lambda s: foreign.header_stamps(s, "backwards")),
    # 1 s ahead: a third of the short demonstration's frames still pair by header stamp
    "right on a clock of its own": _records(lambda s: foreign.own_clock(s, "right", 10**9)),
    "60 Hz": _records(lambda s: foreign.resampled(s, 60)),
    "15 Hz": _records(lambda s: foreign.resampled(s, 15)),
    "mcap without summary": lambda s, p: foreign.mcap_without_summary(DEMO, p),
    "mcap ros1": lambda s, p: foreign.mcap_ros1(SAMPLES / "exp1_subj01.bag", p),
    "mcap ros2idl": lambda s, p: foreign.mcap_ros2idl(DEMO, p),
    "mcap truncated": _truncated,
    "task scene": lambda s, p: foreign.mcap_without_summary(SAMPLES / "task_exp1_subj01.mcap", p),
}


@pytest.mark.slow
@pytest.mark.parametrize("row", list(CORPUS))
def test_info_verdict_is_what_ingest_does(row: str, short: Short, rig_log, tmp_path: Path) -> None:
    """Each row rewritten from the demonstration's first 30 frames (``short``): the verdict holds
    at any length above the 20 pairs ``info`` reads; the MCAP variants' rows copy committed
    files."""
    make = CORPUS[row]
    if isinstance(make, RigRow):
        path = rig_log(make.rig, make.fmt)
    else:
        path = make(short.source, tmp_path / log_name(row))
    try:
        info = describe(path)  # predicts, unless discovery already failed
        problem, prediction = info.problem, info.prediction
    except LogError as exc:  # a log that does not even open: the CLI prints this one line
        problem, prediction = exc.problem, None
    if prediction is None:
        prediction = predict(path)
    with TemplateStore(tmp_path / "store.db") as store:
        outcome = ingest_log(path, store)
    status = INGESTED if outcome.status == PRESENT else outcome.status
    assert (prediction.status, prediction.reason) == (status, outcome.reason), row
    assert problem == outcome.reason if status == FAILED else problem == ""
    assert "\n" not in outcome.reason
    if status != FAILED:
        assert prediction.pairs > 0
    if status == SKIPPED:
        assert prediction.reason == outcome.reason
