"""The cached typestore is rosbags' store: same definitions, same classes, same bytes."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from tests.conftest import SampleLogs
from tpi_logs.logs import LogReader, typecache
from tpi_logs.logs.schemas import schema_texts


def _build() -> object:
    types = get_typestore(Stores.ROS2_HUMBLE)
    parsed: dict = {}
    for name, text in schema_texts().items():
        parsed.update(get_types_from_msg(text, name))
    types.register(parsed)
    return types


@pytest.fixture
def cache_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setattr(typecache, "cache_folders", lambda: [tmp_path])
    return tmp_path


def _cached(built: list[int]) -> object:
    def build() -> object:
        built.append(1)
        return _build()

    return typecache.cached_typestore("ros2_humble", schema_texts(), build)  # type: ignore[arg-type]


def test_the_cache_holds_the_stores_definitions_exactly(cache_dir: Path) -> None:
    built: list[int] = []
    first, second = _cached(built), _cached(built)
    assert built == [1]  # built once, then read from the file
    assert len(list(cache_dir.glob("typestore-ros2_humble-*.json"))) == 1
    assert second.fielddefs == first.fielddefs == _build().fielddefs  # type: ignore[attr-defined]
    name = "sensor_msgs/msg/CameraInfo"
    assert "tpi_msgs/msg/PlanInfo" in second.types  # type: ignore[attr-defined]
    fields = [f.name for f in dataclasses.fields(second.types[name])]  # type: ignore[attr-defined]
    assert fields == [f.name for f in dataclasses.fields(_build().types[name])]  # type: ignore[attr-defined]


def test_messages_decode_and_serialise_to_the_same_bytes(
    cache_dir: Path, sample_logs: SampleLogs
) -> None:
    cached, built = _cached([]), _cached([])  # the second is the lazy one
    assert type(built.types).__name__ == "_LazyTypes"  # type: ignore[attr-defined]
    reference = _build()
    with LogReader(sample_logs.log(5, 2, task=True)) as reader:
        for message in reader.messages():
            theirs = reference.deserialize_cdr(message.raw, message.msgtype)  # type: ignore[attr-defined]
            ours = built.deserialize_cdr(message.raw, message.msgtype)  # type: ignore[attr-defined]
            assert bytes(built.serialize_cdr(ours, message.msgtype)) == bytes(message.raw)  # type: ignore[attr-defined]
            assert repr(ours).split("(", 1)[1] == repr(theirs).split("(", 1)[1]
    assert cached is not None


def test_a_damaged_cache_file_is_rebuilt(cache_dir: Path) -> None:
    _cached([])
    (path,) = cache_dir.glob("typestore-*.json")
    path.write_text('{"sensor_msgs/msg/Image": [[], [["header", [99, 1]]]]}')
    built: list[int] = []
    again = _cached(built)
    assert built == [1]
    assert again.fielddefs == _build().fielddefs  # type: ignore[attr-defined]
