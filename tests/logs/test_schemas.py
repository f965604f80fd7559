"""The .msg files of schemas/ are the types every part of tpi-logs and every reader agrees on."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.records import Schema as McapSchema
from mcap_ros2.decoder import DecoderFactory
from rosbags.typesys import get_types_from_msg

from tpi_logs.logs.schemas import SCHEMA_DIR, msgdef, ros1_msgdef, schema_texts, typestore
from tpi_logs.template import Role

REPO_SCHEMAS = Path(__file__).resolve().parents[2] / "schemas"
OURS = sorted(schema_texts())


def test_the_package_ships_exactly_the_schemas_folder() -> None:
    files = sorted(p.relative_to(REPO_SCHEMAS) for p in REPO_SCHEMAS.glob("*/msg/*.msg"))
    shipped = sorted(p.relative_to(SCHEMA_DIR) for p in SCHEMA_DIR.glob("*/msg/*.msg"))
    assert files == shipped
    assert len(files) == 12
    for rel in files:
        assert (REPO_SCHEMAS / rel).read_bytes() == (SCHEMA_DIR / rel).read_bytes()


@pytest.mark.parametrize("msgtype", OURS)
def test_own_types_are_registered_and_embedded_verbatim(msgtype: str) -> None:
    assert msgtype in typestore().types
    text = msgdef(msgtype)
    assert text.startswith(schema_texts()[msgtype].rstrip("\n"))
    # an independent parser (mcap_ros2, as Foxglove's) understands the embedded definition
    record = McapSchema(id=1, name=msgtype, encoding="ros2msg", data=text.encode())
    assert DecoderFactory().decoder_for("cdr", record) is not None
    # and rosbags parses it back to the same fields
    parsed = get_types_from_msg(text, msgtype)
    assert parsed[msgtype] == typestore().fielddefs[msgtype]


def test_roles_match_the_data_model() -> None:
    for msgtype in ("tpi_msgs/msg/SceneFeatures", "tpi_msgs/msg/ControlPairs"):
        constants = {name: value for name, _, value in typestore().fielddefs[msgtype][0]}
        assert constants == {role.name: int(role) for role in Role}


def test_ros1_definitions_use_ros1_headers() -> None:
    text, md5 = ros1_msgdef("std_msgs/msg/Header")
    assert md5 == "2176decaecbce78abc3b96ef049fabed"  # the md5sum of ROS 1 std_msgs/Header
    assert "uint32 seq" in text
    for msgtype in OURS:
        text, md5 = ros1_msgdef(msgtype)
        assert len(md5) == 32
        assert "builtin_interfaces" not in text  # ROS 1 spells it `time`


def test_unknown_types_are_refused() -> None:
    with pytest.raises(KeyError, match="nope_msgs/msg/Nope"):
        msgdef("nope_msgs/msg/Nope")
