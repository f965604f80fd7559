"""MCAP files as other tools write them: streaming (no summary), ros1-encoded, ros2idl schemas.

Every file is built from a sample log with mcap's and rosbags' own readers and writers (never
ours), then read by ours and, after ``plan``-style copying, read back by mcap and rosbags.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory
from rosbags.typesys import Stores, get_types_from_idl, get_typestore

from tests.foreign import (
    COMPRESSED_IMAGE_IDL,
    SAMPLES,
    mcap_ros1,
    mcap_ros2idl,
    mcap_without_summary,
)
from tpi_logs.errors import LogError
from tpi_logs.ingest.build import read_log, template_of
from tpi_logs.logs import LogReader, LogWriter

LEFT_IMAGES = "/stereo/left/image_raw/compressed"


@pytest.fixture(scope="module")
def original(sample_logs):
    """The template of the committed exp1_subj01.mcap (the session's: read once per worker)."""
    return sample_logs.template(1, 1)


def same_template(path: Path, original) -> None:
    template, _ = template_of(read_log(path))
    assert template.labels == original.labels
    np.testing.assert_array_equal(template.stamps, original.stamps)
    for camera, pixels in original.paths.items():
        np.testing.assert_allclose(template.paths[camera], pixels, atol=0.01, rtol=0)


def test_mcap_without_summary_is_read_sequentially(tmp_path: Path, original) -> None:
    path = mcap_without_summary(SAMPLES / "exp1_subj01.mcap", tmp_path / "streamed.mcap")
    with path.open("rb") as f:
        assert make_reader(f).get_summary() is None  # really written without one
    with LogReader(SAMPLES / "exp1_subj01.mcap") as ours, LogReader(path) as streamed:
        assert streamed.topics == ours.topics
        assert (streamed.start_ns, streamed.end_ns) == (ours.start_ns, ours.end_ns)
        assert streamed.metadata == ours.metadata
    same_template(path, original)


@pytest.mark.parametrize("keep", [0.5, 0.97])
def test_truncated_mcap_without_summary_is_still_refused(tmp_path: Path, keep: float) -> None:
    path = mcap_without_summary(SAMPLES / "exp1_subj01.mcap", tmp_path / "streamed.mcap")
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(LogError, match="corrupt or truncated") as err, LogReader(path) as reader:
        for message in reader.messages():
            reader.decode(message)
    assert str(path) in str(err.value)


def test_ros1_encoded_mcap_gives_the_same_template(tmp_path: Path, original) -> None:
    path = mcap_ros1(SAMPLES / "exp1_subj01.bag", tmp_path / "ros1.mcap")
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert {c.message_encoding for c in summary.channels.values()} == {"ros1"}
    same_template(path, original)


def copy_through_ours(src: Path, dst: Path) -> Path:
    """What ``plan`` does with the task log: every message copied with ``write_raw``."""
    with LogReader(src) as reader, LogWriter(dst, "mcap") as writer:
        for message in reader.messages():
            writer.write_raw(message)
    return dst


def test_ros1_encoded_mcap_survives_a_copy(tmp_path: Path) -> None:
    src = mcap_ros1(SAMPLES / "exp1_subj01.bag", tmp_path / "ros1.mcap")
    out = copy_through_ours(src, tmp_path / "copy.mcap")
    with src.open("rb") as f:
        before = {(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages()}
    with out.open("rb") as f:
        reader = make_reader(f, decoder_factories=[Ros1DecoderFactory()])
        after = set()
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert (channel.message_encoding, schema.encoding) == ("ros1", "ros1msg")
            assert "/msg/" not in schema.name and decoded is not None
            after.add((channel.topic, message.log_time, message.data))
    assert after == before


def test_ros2idl_schemas_keep_their_encoding_in_a_copy(tmp_path: Path) -> None:
    src = mcap_ros2idl(SAMPLES / "task_exp1_subj01.mcap", tmp_path / "idl.mcap")
    out = copy_through_ours(src, tmp_path / "copy.mcap")
    with out.open("rb") as f:
        summary = make_reader(f).get_summary()
    by_name = {s.name: s for s in summary.schemas.values()}
    image = by_name["sensor_msgs/msg/CompressedImage"]
    assert (image.encoding, image.data.decode()) == ("ros2idl", COMPRESSED_IMAGE_IDL)
    assert by_name["sensor_msgs/msg/CameraInfo"].encoding == "ros2msg"
    # rosbags parses the IDL it finds there and decodes the images with it
    types = get_typestore(Stores.EMPTY)
    for part in COMPRESSED_IMAGE_IDL.split("=" * 80 + "\nIDL: ")[1:]:
        types.register(get_types_from_idl(part.split("\n", 1)[1]))
    with out.open("rb") as f:
        images = [
            types.deserialize_cdr(m.data, "sensor_msgs/msg/CompressedImage")
            for _, _, m in make_reader(f).iter_messages(topics=[LEFT_IMAGES])
        ]
    assert len(images) == 20 and all(i.format.startswith("jpeg") for i in images)
    # mcap-ros2 decodes every ros2msg channel of the copy (it has no IDL parser)
    msg_channels = [c for c in summary.channels.values() if c.schema_id != image.id]
    msg_topics = [c.topic for c in msg_channels]
    counts = summary.statistics.channel_message_counts
    with out.open("rb") as f:
        reader = make_reader(f, decoder_factories=[Ros2DecoderFactory()])
        decoded = [c.topic for _, c, _, d in reader.iter_decoded_messages(topics=msg_topics)]
    assert set(decoded) == set(msg_topics) and len(decoded) == sum(
        counts[c.id] for c in msg_channels
    )


def test_a_ros2idl_definition_unlike_the_contract_is_refused(tmp_path: Path) -> None:
    wrong = COMPRESSED_IMAGE_IDL.replace("string format;", "string encoding;")
    idl = {"sensor_msgs/msg/CompressedImage": wrong}
    path = mcap_ros2idl(SAMPLES / "task_exp1_subj01.mcap", tmp_path / "idl.mcap", idl)
    with LogReader(path) as reader:
        message = next(reader.messages([LEFT_IMAGES]))
        with pytest.raises(LogError, match="definition of sensor_msgs/msg/CompressedImage differs"):
            reader.decode(message)
