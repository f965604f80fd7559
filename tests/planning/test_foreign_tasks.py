"""``plan`` on task logs in MCAP variants other tools write: streamed without a summary,
ros1-encoded, ros2idl schemas. The planned log keeps every channel's encodings, so rosbags,
mcap's decoders and rerun read it as they read the task."""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory
from rosbags.highlevel import AnyReader

from tests.foreign import SAMPLES, mcap_ros1, mcap_ros2idl, mcap_without_summary
from tpi_logs.planning.run import run_plan

TASK = SAMPLES / "task_exp1_subj01.mcap"
RERUN = shutil.which("rerun")

VARIANTS: dict[str, Callable[[Path], Path]] = {
    "without summary": lambda p: mcap_without_summary(TASK, p),
    "ros2idl": lambda p: mcap_ros2idl(TASK, p),
    "ros1": lambda p: mcap_ros1(SAMPLES / "exp1_subj01.bag", p),  # a demonstration as the task
}


@pytest.fixture(scope="module")
def store(sample_logs, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return sample_logs.store(tmp_path_factory.mktemp("store") / "templates.db", [(1, 1)])


def _schemas(path: Path) -> dict[str, tuple[str, str]]:
    """topic → (message encoding, schema encoding), from mcap's reader."""
    with path.open("rb") as f:
        reader = make_reader(f)
        out = {}
        for schema, channel, _ in reader.iter_messages(log_time_order=False):
            out[channel.topic] = (channel.message_encoding, schema.encoding)
    return out


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_planned_log_keeps_the_task_channels_readable(variant, store, tmp_path: Path) -> None:
    task = VARIANTS[variant](tmp_path / "task.mcap")
    run = run_plan(task, store)
    out = run.out_path
    before, after = _schemas(task), _schemas(out)
    assert {t: after[t] for t in before} == before  # every task channel as it was
    assert after["/tpi/plan/path"] == ("cdr", "ros2msg")
    factories = [Ros1DecoderFactory(), Ros2DecoderFactory()]
    msg_topics = [t for t, (_, schema) in after.items() if schema != "ros2idl"]
    with out.open("rb") as f:
        reader = make_reader(f, decoder_factories=factories)
        decoded = {c.topic for _, c, _, d in reader.iter_decoded_messages(topics=msg_topics)}
    assert decoded == set(msg_topics)
    if variant != "ros1":  # rosbags reads CDR MCAP, IDL definitions included
        with AnyReader([out]) as reader:
            messages = [(c, reader.deserialize(raw, c.msgtype)) for c, _, raw in reader.messages()]
        topics = {c.topic for c, msg in messages if msg is not None}
        assert topics == set(after)
    if RERUN is not None:
        rrd = tmp_path / "out.rrd"
        convert = [RERUN, "mcap", "convert", str(out), "-o", str(rrd)]
        subprocess.run(convert, check=True, capture_output=True, timeout=120)
        printed = subprocess.run(
            [RERUN, "rrd", "print", str(rrd)], check=True, capture_output=True, text=True
        ).stdout
        assert "/tpi/plan/pose" in printed
