"""Bounded work on hostile input: frame sizes checked from the header before any decoding."""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import SampleLogs
from tests.faults.corpus import copy_mcap
from tpi_logs.errors import LogError, TpiError
from tpi_logs.ingest.compressed import PNG_MAGIC, decode_rgb, image_size
from tpi_logs.ingest.config import load_config
from tpi_logs.ingest.run import FAILED, INGESTED, ingest_paths
from tpi_logs.logs.read import Message
from tpi_logs.logs.schemas import typestore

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
