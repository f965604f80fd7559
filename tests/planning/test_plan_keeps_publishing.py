"""``plan`` keeps how each task channel was published: ROS 2 QoS, ROS 1 latching, MCAP metadata.

``ros2 bag record`` stores each topic's offered QoS profiles and ``ros2 bag play`` publishes
with them; ``rosbag record`` stores each connection's caller id and latching flag. A latched
``/tf_static`` or ``camera_info`` played from the planned log without them reaches no
subscriber that starts later (RViz, a calibration node). The planned log dropped all of it,
and an MCAP channel's metadata too. The tasks are the committed sample task rewritten by
rosbags' and mcap's own writers; the planned logs are read back by the same libraries.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag1 import Reader as Bag1Reader
from rosbags.rosbag1 import Writer as Bag1Writer
from rosbags.rosbag2 import Reader as Bag2Reader
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Bag2Writer

from tests.commands import tpi
from tests.foreign import SAMPLES, Source, as_ros1, ros1_typestore, sample_records
from tests.mcap_copies import ChannelCopies

TASK = SAMPLES / "task_exp5_subj02.mcap"
NEVER = QosTime(0, 0)
LATCHED = Qos(
    QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
    NEVER, NEVER, QosLiveliness.AUTOMATIC, NEVER, False,
)  # fmt: skip
SENSOR = Qos(
    QosHistory.KEEP_LAST, 5, QosReliability.BEST_EFFORT, QosDurability.VOLATILE,
    NEVER, NEVER, QosLiveliness.AUTOMATIC, NEVER, False,
)  # fmt: skip


def latched(topic: str) -> bool:
    return topic.endswith("camera_info") or topic == "/tpi/demo_info"


@pytest.fixture(scope="module")
def task() -> Source:
    return sample_records(TASK)


def ros2_task(path: Path, source: Source, storage: StoragePlugin) -> Path:
    with Bag2Writer(path, version=9, storage_plugin=storage) as writer:
        conns: dict[str, Any] = {}
        for r in source.records:
            if r.topic not in conns:
                qos = [LATCHED] if latched(r.topic) else [SENSOR]
                conns[r.topic] = writer.add_connection(
                    r.topic, r.msgtype, typestore=source.store, offered_qos_profiles=qos
                )
            writer.write(conns[r.topic], r.log_ns, source.store.serialize_cdr(r.msg, r.msgtype))
    return path


def ros1_task(path: Path, source: Source) -> Path:
    noetic = ros1_typestore(source.store, {r.msgtype for r in source.records})
    with Bag1Writer(path) as writer:
        conns: dict[str, Any] = {}
        for r in source.records:
            if r.topic not in conns:
                conns[r.topic] = writer.add_connection(
                    r.topic,
                    r.msgtype,
                    typestore=noetic,
                    callerid=f"/driver{len(conns)}",
                    latching=1 if latched(r.topic) else None,
                )
            raw = noetic.serialize_ros1(as_ros1(r.msg, noetic), r.msgtype)
            writer.write(conns[r.topic], r.log_ns, raw)
    return path


def mcap_task(path: Path) -> Path:
    with TASK.open("rb") as src, path.open("wb") as out:
        writer = McapWriter(out)
        writer.start(profile="ros2", library="tests (mcap writer)")
        copies = ChannelCopies(writer)
        for schema, channel, message in make_reader(src).iter_messages(log_time_order=False):
            metadata = {"durability": "transient_local"} if latched(channel.topic) else {}
            writer.add_message(
                copies.channel(schema, channel, metadata),
                message.log_time,
                message.data,
                message.publish_time,
            )
        writer.finish()
    return path


def publishing(path: Path, fmt: str) -> dict[str, Any]:
    """topic → how its channel says it was published, by the format's own reader."""
    if fmt == "mcap":
        with path.open("rb") as f:
            summary = make_reader(f).get_summary()
            assert summary is not None
            return {c.topic: dict(c.metadata) for c in summary.channels.values()}
    if fmt == "ros1":
        with Bag1Reader(path) as bag:
            return {c.topic: (c.ext.callerid, c.ext.latching) for c in bag.connections}
    with Bag2Reader(path) as bag:
        return {c.topic: c.ext.offered_qos_profiles for c in bag.connections}


@pytest.mark.parametrize("fmt", ["ros2", "ros2-mcap", "ros1", "mcap"])
def test_the_planned_log_keeps_each_channel_s_publishing(
    fmt: str, task: Source, store: Path, tmp_path: Path
) -> None:
    if fmt == "ros2":
        path = ros2_task(tmp_path / "task", task, StoragePlugin.SQLITE3)
    elif fmt == "ros2-mcap":
        path = ros2_task(tmp_path / "task", task, StoragePlugin.MCAP)
    elif fmt == "ros1":
        path = ros1_task(tmp_path / "task.bag", task)
    else:
        path = mcap_task(tmp_path / "task.mcap")
    before = publishing(path, fmt)
    assert any(before.values())  # the task says how its channels were published
    out = tmp_path / ("planned" + ("" if fmt.startswith("ros2") else path.suffix))
    ran = tpi("plan", "--task", path, "--store", store, "--out", out)
    assert ran.returncode == 0, ran.stdout + ran.stderr
    after = publishing(out, fmt)
    assert {topic: after[topic] for topic in before} == before
