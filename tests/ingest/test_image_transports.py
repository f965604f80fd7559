"""Image topics of other image_transport plugins beside a camera's images.

image_transport advertises every plugin's topic for each image: ``.../compressed``,
``.../compressedDepth`` (also a ``CompressedImage``), ``.../theora``. On a colour image the
compressedDepth plugin publishes nothing (it only takes 16UC1 and 32FC1 depth), so
``ros2 bag record -a`` (or ``-e '.*compressed.*'``) keeps the topics with no messages. A bag of
only compressed images then held two "pairs", ``.../compressed`` and ``.../compressedDepth``,
and every command refused it as ambiguous. The bag is written by rosbags' own writer.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest
from rosbags.rosbag2 import Writer as Bag2Writer

from tests.commands import tpi
from tests.foreign import COMPRESSED, SIDES, ZED, Source, Stream, rig_records

NS = "/zed2/zed_node"
IMAGES = {s: f"{NS}/{s}/image_rect_color/compressed" for s in SIDES}
DEPTH_TRANSPORT = {s: f"{NS}/{s}/image_rect_color/compressedDepth" for s in SIDES}
ZED_COMPRESSED = replace(
    ZED,
    images={s: (Stream(IMAGES[s], "compressed:bgra8; jpeg compressed bgr8"),) for s in SIDES},
)


@pytest.fixture(scope="module")
def bag(demo: Source, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A ZED bag of compressed images, with the compressedDepth topics the recorder kept empty."""
    path = tmp_path_factory.mktemp("transports") / "zed_compressed"
    store = demo.store
    records = rig_records(demo, ZED_COMPRESSED)
    with Bag2Writer(path, version=8) as writer:
        conns = {
            t: writer.add_connection(t, COMPRESSED, typestore=store)
            for t in DEPTH_TRANSPORT.values()
        }
        for r in records:
            if r.topic not in conns:
                conns[r.topic] = writer.add_connection(r.topic, r.msgtype, typestore=store)
            writer.write(conns[r.topic], r.log_ns, store.serialize_cdr(r.msg, r.msgtype))
    return path


def test_info_reads_the_compressed_pair_not_the_empty_compressed_depth_topics(bag: Path) -> None:
    ran = tpi("info", "--json", bag)
    assert ran.returncode == 0, ran.stdout + ran.stderr
    shown = json.loads(ran.stdout)
    uses = {t["topic"]: t["use"] for t in shown["topics"]}
    assert uses[IMAGES["left"]].startswith("left images")
    assert uses[IMAGES["right"]].startswith("right images")
    assert all(uses[t] == "not used" for t in DEPTH_TRANSPORT.values())
    assert shown["ingest"]["status"] == "ingested"


def test_ingest_takes_it_without_a_flag(bag: Path, tmp_path: Path) -> None:
    ran = tpi("ingest", bag, "--store", tmp_path / "s.sqlite")
    assert ran.returncode == 0, ran.stdout + ran.stderr
    assert "1 ingested" in ran.stdout
