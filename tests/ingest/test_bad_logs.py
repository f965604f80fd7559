"""Logs ingest cannot use: each fails with one line naming the file and why; the others go on."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.commands import tpi
from tests.ingest.conftest import Short, rewrite
from tpi_logs.ingest.run import FAILED, INGESTED, ingest_paths
from tpi_logs.logs.schemas import typestore


def failure(log: Path, tmp_path: Path) -> str:
    [outcome] = ingest_paths([log], tmp_path / "store.sqlite")
    assert outcome.status == FAILED, outcome
    return outcome.reason


@pytest.mark.parametrize("name", ["mcap", "ros1"])
@pytest.mark.parametrize("keep", [0.05, 0.5, 0.97])
def test_truncated_logs_fail_with_a_reason(
    name: str, keep: float, logs: dict[str, Path], tmp_path: Path
) -> None:
    data = logs[name].read_bytes()
    cut = tmp_path / logs[name].name
    cut.write_bytes(data[: int(len(data) * keep)])
    reason = failure(cut, tmp_path)
    assert "truncated" in reason or "corrupt" in reason
    assert logs[name].read_bytes() == data  # inputs are never modified


@pytest.mark.parametrize(
    ("name", "region"),
    [("mcap", (0.1, 0.9)), ("ros1", (0.0, 0.002)), ("ros1", (0.995, 1.0))],
)
def test_flipped_bytes_fail_with_a_reason(
    name: str, region: tuple[float, float], logs: dict[str, Path], tmp_path: Path
) -> None:
    """MCAP chunks carry CRCs, so damage anywhere is found; a ROS 1 bag has no checksums, so
    only damage to its records (bag header, chunk headers, index at the end) can be."""
    data = bytearray(logs[name].read_bytes())
    rng = np.random.default_rng(3)
    lo, hi = (max(int(len(data) * f), 13) for f in region)
    for at in rng.integers(lo, hi, 64):
        data[at] ^= 0xFF
    bad = tmp_path / logs[name].name
    bad.write_bytes(bytes(data))
    reason = failure(bad, tmp_path)
    assert reason and "\n" not in reason


def _zero_info(topic: str, msgtype: str, msg: Any) -> list[tuple[str, str, Any]]:
    if msgtype == "sensor_msgs/msg/CameraInfo":
        for name in ("k", "p", "d"):
            setattr(msg, name, np.zeros_like(getattr(msg, name)))
    return [(topic, msgtype, msg)]


def _left_only(topic: str, msgtype: str, msg: Any) -> list[tuple[str, str, Any]]:
    return [] if topic.startswith("/stereo/right") else [(topic, msgtype, msg)]


def _no_info(topic: str, msgtype: str, msg: Any) -> list[tuple[str, str, Any]]:
    return [] if msgtype == "sensor_msgs/msg/CameraInfo" else [(topic, msgtype, msg)]


def _strings_on_image_topics(topic: str, msgtype: str, msg: Any) -> list[tuple[str, str, Any]]:
    if "image_raw" in topic:
        return [(topic, "std_msgs/msg/String", typestore().types["std_msgs/msg/String"](data="x"))]
    return [(topic, msgtype, msg)]


def _info_on_image_topics(topic: str, msgtype: str, msg: Any) -> list[tuple[str, str, Any]]:
    if "image_raw" in topic:
        return []
    if msgtype == "sensor_msgs/msg/CameraInfo":  # CameraInfo where the images should be
        return [(topic, msgtype, msg), (topic.replace("camera_info", "image_raw"), msgtype, msg)]
    return [(topic, msgtype, msg)]


@pytest.mark.parametrize(
    ("transform", "reason"),
    [
        (_zero_info, "CameraInfo has no calibration (K or P is zero)"),
        (_left_only, "no stereo pair: only the left camera (/stereo/left/image_raw/compressed)"),
        (_no_info, "missing calibration: no CameraInfo for the left camera"),
        (_strings_on_image_topics, "/stereo/left/image_raw/compressed is std_msgs/msg/String"),
        (_info_on_image_topics, "/stereo/left/image_raw is sensor_msgs/msg/CameraInfo"),
    ],
)
@pytest.mark.parametrize("fmt", ["mcap", "ros1"])
def test_unusable_logs_name_the_problem(
    transform: Any, reason: str, fmt: str, short: Short, tmp_path: Path
) -> None:
    """The demonstration's first 30 frames (``short``) rewritten: the problems hold at any
    length."""
    log = rewrite(short.log, tmp_path / f"bad.{'bag' if fmt == 'ros1' else 'mcap'}", fmt, transform)
    assert reason in failure(log, tmp_path)


@pytest.mark.slow
def test_the_cli_reports_failures_in_one_line_and_goes_on(
    logs: dict[str, Path], short: Short, tmp_path: Path
) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(logs["mcap"].read_bytes()[:50_000])
    good = short.log  # the demonstration's first 30 frames: any good log will do
    result = tpi("ingest", "--store", tmp_path / "s.sqlite", cut, good)
    assert result.returncode == 1
    assert "Traceback" not in result.stdout + result.stderr
    assert "1 ingested, 1 failed" in result.stdout
    [line] = [ln for ln in result.stdout.splitlines() if ln.startswith("failed:")]
    assert str(cut) in line and "truncated" in line
    outcomes = ingest_paths([good], tmp_path / "s.sqlite")
    assert outcomes[0].status != INGESTED  # the good file went in despite the bad one
