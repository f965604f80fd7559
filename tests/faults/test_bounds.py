"""Bounded work on hostile input: frame sizes checked from the header before any decoding,
planner and command-line options range-checked with the argument named."""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
import pytest

from tests.commands import tpi
from tests.conftest import SampleLogs
from tests.faults.corpus import copy_mcap
from tpi_logs.errors import InvalidArgumentError, LogError, TpiError
from tpi_logs.evaluation.cases import StudyOptions
from tpi_logs.evaluation.command import evaluate
from tpi_logs.imitation.cloud import MAX_CLOUD_CELLS, candidate_cloud
from tpi_logs.ingest.config import config_from_options, load_config
from tpi_logs.ingest.run import FAILED, INGESTED, ingest_paths
from tpi_logs.logs.compressed import PNG_MAGIC, decode_rgb, image_size
from tpi_logs.logs.read import Message
from tpi_logs.logs.schemas import typestore
from tpi_logs.planning.task import PlanOptions
from tpi_logs.viewer.command import view

COMPRESSED = "sensor_msgs/msg/CompressedImage"


def png_chunk(kind: bytes, data: bytes) -> bytes:
    return len(data).to_bytes(4, "big") + kind + data + zlib.crc32(kind + data).to_bytes(4, "big")


def bilevel_png(width: int, height: int) -> bytes:
    """A valid 1-bit PNG of ``width`` x ``height`` black pixels: a few KB for 10^8 pixels."""
    rows = (b"\x00" + bytes((width + 7) // 8)) * height
    header = width.to_bytes(4, "big") + height.to_bytes(4, "big") + bytes([1, 0, 0, 0, 0])
    return (
        PNG_MAGIC
        + png_chunk(b"IHDR", header)
        + png_chunk(b"IDAT", zlib.compress(rows, 9))
        + png_chunk(b"IEND", b"")
    )


def test_the_size_comes_from_the_header(sample_logs: SampleLogs) -> None:
    assert image_size(bilevel_png(640, 480), "x") == (640, 480)
    huge = bilevel_png(10_000, 10_000)
    assert len(huge) < 100_000
    with pytest.raises(LogError, match="10000x10000 image is larger than the maximum 8192x8192"):
        decode_rgb(huge, "frame")
    assert decode_rgb(huge, "frame", (10_000, 10_000)).shape == (10_000, 10_000, 3)


def test_a_log_of_huge_png_frames_is_refused_before_decoding(
    sample_logs: SampleLogs, tmp_path: Path
) -> None:
    """The issue's 76 KB MCAP of 10000x10000 PNG frames, rewritten by mcap's writer."""
    huge = bilevel_png(10_000, 10_000)

    def png_frames(message: Message) -> bytes:
        if message.msgtype != COMPRESSED:
            return message.raw
        msg = typestore().deserialize_cdr(message.raw, COMPRESSED)
        msg.format = "png"
        msg.data = np.frombuffer(huge, dtype=np.uint8)
        return bytes(typestore().serialize_cdr(msg, COMPRESSED))

    log = copy_mcap(sample_logs.log(1, 1), tmp_path / "huge.mcap", transform=png_frames)
    (outcome,) = ingest_paths([log], tmp_path / "store.sqlite")
    assert outcome.status == FAILED
    assert "10000x10000 image is larger than the maximum 8192x8192" in outcome.reason
    assert "[images] max_size" in outcome.reason


def test_the_maximum_is_configurable(sample_logs: SampleLogs, tmp_path: Path) -> None:
    config = tmp_path / "small.toml"
    config.write_text("[images]\nmax_size = [200, 200]\n")
    (small,) = ingest_paths([sample_logs.log(1, 1)], tmp_path / "a.sqlite", load_config(config))
    assert small.status == FAILED and "larger than the maximum 200x200" in small.reason
    config.write_text("[images]\nmax_size = [640, 480]\n")
    (fits,) = ingest_paths([sample_logs.log(1, 1)], tmp_path / "b.sqlite", load_config(config))
    assert fits.status == INGESTED


@pytest.mark.parametrize("value", ["[0, 100]", "[100]", '"big"', "[1e9, 100]", "[100, 70000]"])
def test_a_bad_maximum_is_refused(tmp_path: Path, value: str) -> None:
    config = tmp_path / "bad.toml"
    config.write_text(f"[images]\nmax_size = {value}\n")
    with pytest.raises(TpiError, match=r"images\.max_size must be \[width, height\]"):
        load_config(config)


# --- planner and command-line options: range-checked, the argument named -------------------


@pytest.mark.parametrize("radius", [1e9, 50.0, 16.5, -1.0, float("nan"), float("inf")])
def test_a_cloud_radius_beyond_its_bound_is_refused(radius: float) -> None:
    with pytest.raises(InvalidArgumentError, match=r"^radius .*between 0 and 16 \(16 steps"):
        candidate_cloud(np.zeros((3, 2)), radius=radius, grid=1.0)


def test_the_bound_is_relative_to_the_grid_and_the_dimension() -> None:
    assert candidate_cloud(np.zeros((3, 2)), radius=16.0).counts().max() <= MAX_CLOUD_CELLS
    assert candidate_cloud(np.zeros((3, 2)), radius=160.0, grid=10.0).half == 16
    assert candidate_cloud(np.zeros((3, 3)), radius=0.004, grid=0.001).half == 4
    with pytest.raises(InvalidArgumentError, match=r"between 0 and 0\.004 .* in 3-D"):
        candidate_cloud(np.zeros((3, 3)), radius=0.005, grid=0.001)
    for grid in (0.0, -1.0, float("nan")):
        with pytest.raises(InvalidArgumentError, match=r"^grid"):
            candidate_cloud(np.zeros((3, 2)), radius=0.0, grid=grid)
    with pytest.raises(InvalidArgumentError, match=r"^grid .*too fine"):
        candidate_cloud(np.full((3, 2), 100.0), radius=0.0, grid=1e-300)


@pytest.mark.parametrize(
    ("options", "named"),
    [
        ({"radius": 1e9}, "radius"),
        ({"radius": 50.0}, "radius"),
        ({"lam": float("inf")}, "lam"),
        ({"lam": float("nan")}, "lam"),
        ({"top": 0}, "top"),
        ({"top": 10_000}, "top"),
        ({"fuse": 1000}, "fuse"),
        ({"max_iterations": 0}, "max_iterations"),
        ({"world_radius": 1.0}, "world_radius"),
    ],
)
def test_plan_options_out_of_range_are_refused(options: dict[str, float], named: str) -> None:
    with pytest.raises(InvalidArgumentError, match=f"^{named} ") as caught:
        PlanOptions(**options).check()  # type: ignore[arg-type]
    assert caught.value.argument == named


def test_plan_with_a_huge_radius_is_one_line_and_writes_nothing(
    sample_logs: SampleLogs, tmp_path: Path
) -> None:
    store = sample_logs.store(tmp_path / "store.sqlite", [(1, 1)])
    out = tmp_path / "plan.mcap"
    task = sample_logs.log(1, 1, task=True)
    result = tpi(
        "plan", "--task", str(task), "--store", str(store), "--radius", "1e9", "--out", str(out)
    )
    assert result.returncode == 1
    assert result.stderr.startswith("error: --radius 1000000000.0: must be between 0 and 16")
    assert len(result.stderr.splitlines()) == 1 and not out.exists()


@pytest.mark.parametrize(
    ("options", "named"),
    [({"radius": 1e9}, "radius"), ({"fuse": -1}, "fuse"), ({"lam": -1.0}, "lam")],
)
def test_study_options_out_of_range_are_refused(options: dict[str, float], named: str) -> None:
    with pytest.raises(InvalidArgumentError, match=f"^{named} "):
        StudyOptions(**options).check()  # type: ignore[arg-type]


def test_evaluate_refuses_zero_workers_before_touching_anything(tmp_path: Path) -> None:
    with pytest.raises(InvalidArgumentError, match=r"^workers 0: must be between 1 and"):
        evaluate(tmp_path / "no-store.sqlite", tmp_path / "out", workers=0)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("port", "web_port", "named"), [(0, 9090, "port"), (9876, 70000, "web_port")]
)
def test_view_ports_out_of_range_are_refused(
    tmp_path: Path, port: int, web_port: int, named: str
) -> None:
    with pytest.raises(InvalidArgumentError, match=f"^{named} "):
        view([tmp_path / "log.mcap"], port=port, web_port=web_port)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -1.0, 0.0, 1e12])
def test_a_pair_tolerance_out_of_range_is_refused(value: float) -> None:
    with pytest.raises(InvalidArgumentError, match=r"^--pair-tolerance-ms .*in \(0, 1000\]"):
        config_from_options(None, None, None, pair_tolerance_ms=value)
