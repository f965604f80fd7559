"""Real logs for the ingest tests (the session's sample logs) and a log rewriter."""

from __future__ import annotations

import fcntl
import functools
import hashlib
import os
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.conftest import SampleLogs, load_marker_kernel
from tests.foreign import SAMPLES, Rig, Source, build, first_frames, sample_records, write_log
from tpi_logs.evaluation.ground_truth import read_ground_truth
from tpi_logs.ingest.build import read_log, template_of
from tpi_logs.logs.read import LogReader
from tpi_logs.logs.write import LogWriter
from tpi_logs.sample.record import write_log as write_sample_log
from tpi_logs.sample.world import make_demonstration
from tpi_logs.template import CAMERAS, Template
from tpi_logs.vision.undistort import undistort_points

Transform = Callable[[str, str, Any], list[tuple[str, str, Any]]]


@pytest.fixture(scope="session", autouse=True)
def _marker_kernel() -> None:
    """The compiled marker kernel, loaded once per worker before its first ingest test, so every
    log is read with it (``vision.markers.kernel_pays``), as a process ingesting several logs
    reads them, instead of by its numpy twin: the same positions bit for bit
    (``tests/vision/test_blobs.py``; the twin's ingest in ``test_ingest.py``) at about 2.3x the
    CPU per frame. On a cold numba cache the kernel is compiled here, once per run
    (``compiled.compile_lock``: the other worker waits and loads it)."""
    load_marker_kernel()


@pytest.fixture(scope="session")
def logs(sample_logs: SampleLogs) -> dict[str, Path]:
    """Two demonstrations in all formats (JPEG and raw rgb8 frames) and one task scene."""
    return {
        "mcap": sample_logs.log(1, 1, "mcap"),
        "ros1": sample_logs.log(1, 1, "ros1"),
        "ros2": sample_logs.log(1, 1, "ros2"),
        "exp5": sample_logs.log(5, 2, "mcap"),
        "exp5_raw": sample_logs.log(5, 2, "ros2-mcap", compressed=False),
        "task": sample_logs.log(5, 2, "mcap", task=True),
    }


def rewrite(src: Path, dst: Path, fmt: str, transform: Transform) -> Path:
    """Copy a log message by message through ``transform`` (decoded in, typestore objects out)."""
    with LogReader(src) as reader, LogWriter(dst, fmt) as writer:
        for message in reader.messages():
            for topic, msgtype, msg in transform(
                message.topic, message.msgtype, reader.decode(message)
            ):
                writer.write(topic, msgtype, msg, message.stamp_ns)
    return dst


@pytest.fixture(scope="session")
def demo() -> Source:
    """The committed sample demonstration (1, 1), decoded by mcap and rosbags for
    ``tests/foreign.py`` to rewrite."""
    return sample_records(SAMPLES / "exp1_subj01.mcap")


@pytest.fixture(scope="session")
def task() -> Source:
    """Its task scene, decoded the same way."""
    return sample_records(SAMPLES / "task_exp1_subj01.mcap")


SHORT_TASK_FRAMES = 10
"""Frames per camera of ``short_task``: 0.5 s of the task scene's 1 s at rest."""


@pytest.fixture(scope="session")
def short_task(task: Source) -> Source:
    """The task scene's first ``SHORT_TASK_FRAMES`` frames, for a test whose assertion holds at
    any length (``plan`` takes a rig's task, or refuses it in one line): the plan reads and
    writes back half the frames."""
    return first_frames(task, SHORT_TASK_FRAMES)


@pytest.fixture(scope="session")
def original(sample_logs: SampleLogs) -> Template:
    """The template ingest makes of the committed sample_logs/exp1_subj01.mcap (``demo``)."""
    return sample_logs.template(1, 1)


SHORT_FRAMES = 30
"""Frames per camera of ``short``: 1.5 s of the sample's 3.1 (its 0.4 s of rest and most
of the reach), more than the 20 stereo pairs ``info`` predicts from (``ingest.info``)."""


@dataclass(frozen=True)
class Short:
    """The sample demonstration's first ``SHORT_FRAMES`` frames: the decoded records for
    ``tests/foreign.py`` to rewrite, the log they make as the sample writes it (mcap's writer,
    the sample's topics, messages and JPEG frames) and the template ingest makes of that log."""

    source: Source
    log: Path
    template: Template


@pytest.fixture(scope="session")
def short(demo: Source, tmp_path_factory: pytest.TempPathFactory) -> Short:
    """``Short`` for a test whose assertion holds at any length (a rig rewritten, a refusal, a
    flag): a rewrite of it costs about half the whole demonstration's CPU to write and to
    ingest (measured 0.20 s against 0.34 s to ingest a ZED rewrite, 0.1 s against 0.24 s to
    write it).
    The full ``demo`` stays for what compares with the ground truth or needs the whole motion.
    Made once per worker."""
    load_marker_kernel()
    source = first_frames(demo, SHORT_FRAMES)
    log = write_log(tmp_path_factory.mktemp("short") / "exp1_subj01.mcap", source.records,
                    "mcap", source.store)  # fmt: skip
    return Short(source, log, template_of(read_log(log))[0])


RIG_SUFFIX = {"mcap": ".mcap", "mcap-ros1": ".mcap", "ros1": ".bag", "ros2": "", "ros2-mcap": ""}
"""File name ending of a ``tests/foreign.py`` log per format (ROS 2 bags are folders)."""


@pytest.fixture(scope="session")
def rig_log(sample_logs: SampleLogs, short: Short, short_task: Source) -> Callable[..., Path]:
    """``rig_log(rig, fmt="mcap", task=False)``: ``short``'s records (with ``task``:
    ``short_task``'s) rewritten for ``rig`` into a ``fmt`` log (``foreign.build``), once per run
    for every test that reads that log (the rig rows of ``test_info_predicts`` and
    ``test_corpus_cli``, ``test_rigs``, ``test_identity``): in the session's sample-logs folder
    that the pytest-xdist workers share, by one worker under a file lock, into a temporary name
    renamed into place. A test may read it, never change it."""
    folder = sample_logs.root / "rigs"
    folder.mkdir(exist_ok=True)
    made: dict[str, Path] = {}

    def built(rig: Rig, fmt: str = "mcap", *, task: bool = False) -> Path:
        key = f"{'task' if task else 'demo'} {fmt} {rig!r}"
        if key not in made:
            digest = hashlib.sha256(key.encode()).hexdigest()[:16]
            name = f"{'task' if task else 'demo'}_{digest}{RIG_SUFFIX[fmt]}"
            path = folder / name
            with open(folder / f".{name}.lock", "w") as lock:
                fcntl.flock(lock, fcntl.LOCK_EX)  # another worker may be writing it
                if not path.exists():
                    partial = folder / f".partial-{os.getpid()}" / name  # bags name files after it
                    partial.parent.mkdir(exist_ok=True)
                    build(partial, short_task if task else short.source, rig, fmt).rename(path)
            made[key] = path
        return made[key]

    return built


FRAME_FIELDS = ("stamps", "stamps_right", "markers")
"""The per-frame fields of a ``sample.world.Demonstration``."""


@dataclass(frozen=True)
class Native:
    """A demonstration the sample world rendered for a rig (``tpi-logs sample --rate/--lens``):
    the log as written by the sample recorder (with its ground truth) and its decoded records
    for ``tests/foreign.py`` to rewrite."""

    log: Path
    source: Source

    @functools.cached_property
    def template(self) -> Template:
        """The template ingest makes of the native log (read once per worker)."""
        return template_of(read_log(self.log))[0]


@pytest.fixture(scope="session")
def native(sample_logs: SampleLogs) -> Callable[..., Native]:
    """``native(rate_hz=20.0, lens="plumb_bob", task=False, seconds=None)``: demonstration
    (1, 1) rendered natively (with ``seconds``: its first ``seconds`` only, the frames the whole
    render starts with), once per run: in the session's sample-logs folder that the
    pytest-xdist workers share (written by one worker under a file lock, into a temporary name
    renamed into place), decoded once per worker."""
    folder = sample_logs.root / "native"
    folder.mkdir(exist_ok=True)
    made: dict[tuple[float, str, bool, float | None], Native] = {}

    def render(
        rate_hz: float = 20.0,
        lens: str = "plumb_bob",
        task: bool = False,
        seconds: float | None = None,
    ) -> Native:
        key = (rate_hz, lens, task, seconds)
        if key not in made:
            cut = "" if seconds is None else f"_{seconds:g}s"
            name = f"{'task_' if task else ''}exp1_subj01_{rate_hz:g}hz_{lens}{cut}.mcap"
            path = folder / name
            with open(folder / f".{path.name}.lock", "w") as lock:
                fcntl.flock(lock, fcntl.LOCK_EX)  # another worker may be rendering it
                if not path.exists():
                    partial = folder / f".partial-{os.getpid()}-{path.name}"
                    demo = make_demonstration(1, 1, rate_hz=rate_hz, lens=lens)
                    if task and seconds is not None:  # the scene at rest for ``seconds``
                        demo = demo.task(seconds)
                    elif seconds is not None:  # as Demonstration.task cuts its frames
                        n = round(seconds * rate_hz)
                        frames = {k: getattr(demo, k)[:n] for k in FRAME_FIELDS}
                        demo = replace(demo, **frames)
                    write_sample_log(partial, demo, "mcap", task=task and seconds is None)
                    partial.rename(path)
            made[key] = Native(path, sample_records(path))
        return made[key]

    return render


def deviation(template: Template, original: Template) -> float:
    """Largest px distance of the template's paths from the original's, in the template's
    rectified pixels (the original's mapped through both projections: scale and centre)."""
    worst = 0.0
    for cam in CAMERAS:
        P, P0 = template.scene.calibration.camera(cam).P, original.scene.calibration.camera(cam).P
        gain = np.array([P[0, 0] / P0[0, 0], P[1, 1] / P0[1, 1]])
        mapped = (original.paths[cam] - P0[:2, 2]) * gain + P[:2, 2]
        worst = max(worst, float(np.nanmax(np.abs(template.paths[cam] - mapped))))
    return worst


@dataclass(frozen=True)
class Accuracy:
    """A template's marker paths against the sample world's ground truth: median and 95th
    percentile px error (rectified, both cameras) and median 3-D error (m)."""

    median_px: float
    p95_px: float
    median_m: float


def accuracy(template: Template, truth_log: Path, frames: int | None = None) -> Accuracy:
    """``template`` against the ground truth recorded in ``truth_log`` (a sample-world log of
    the same camera: its raw pixels mapped through the template's own calibration); with
    ``frames``, the truth's first ``frames`` frames (a template of the log's first frames)."""
    truth = {k: v[:frames] for k, v in read_ground_truth(truth_log).items()}
    cals = template.scene.calibration
    errors = np.concatenate(
        [
            np.linalg.norm(template.paths[c] - undistort_points(truth[c], cals.camera(c)), axis=-1)
            for c in CAMERAS
        ]
    )
    errors = errors[np.isfinite(errors)]  # where the truth says a marker is hidden
    error_3d = np.linalg.norm(template.path_3d - truth["3d"], axis=-1)
    return Accuracy(
        float(np.median(errors)),
        float(np.percentile(errors, 95)),
        float(np.median(error_3d[np.isfinite(error_3d)])),
    )


def assert_near_the_original(template: Template, original: Template, truth_log: Path, px: float):
    """``template`` (a rig that loses information: Bayer, 4:2:2) against the ground truth of
    ``truth_log``: at most ``px`` worse in the median than ``original``, ``2 px`` at the 95th
    percentile, and in 3-D what ``2 px`` of disparity makes at the original's median depth
    (z^2 / (f b) per px)."""
    mine, theirs = accuracy(template, truth_log), accuracy(original, truth_log)
    assert mine.median_px <= theirs.median_px + px
    assert mine.p95_px <= theirs.p95_px + 2 * px
    cal = original.scene.calibration
    z = float(np.nanmedian(original.path_3d[..., 2]))
    assert mine.median_m <= theirs.median_m + z**2 / (cal.left.P[0, 0] * cal.baseline) * (2 * px)


@pytest.fixture(scope="session")
def store(sample_logs: SampleLogs, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real store holding the committed sample demonstration's template (for ``plan``, which
    only reads it), made once per worker from the session's template of (1, 1)."""
    return sample_logs.store(tmp_path_factory.mktemp("store") / "templates.db", [(1, 1)])
