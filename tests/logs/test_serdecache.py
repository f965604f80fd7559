"""rosbags' serialisers from cached bytecode: the same bytes as compiled from source."""

from __future__ import annotations

from pathlib import Path

import pytest
from rosbags.serde import cdr, ros1, utils

from tests.conftest import SampleLogs
from tests.logs.test_typecache import _build
from tpi_logs.logs import LogReader, serdecache, typecache


@pytest.fixture
def cache_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty cache in ``tmp_path`` (the process's table saved and restored around)."""
    monkeypatch.setattr(typecache, "cache_folders", lambda: [tmp_path])
    monkeypatch.setattr(serdecache, "_codes", {})
    monkeypatch.setattr(serdecache, "_new", {})
    return tmp_path


def _store(compile_lines, monkeypatch: pytest.MonkeyPatch):
    """A fresh typestore whose serialisers are compiled by ``compile_lines``."""
    for module in (cdr, ros1):
        monkeypatch.setattr(module, "compile_lines", compile_lines)
    return _build()


def test_cached_serialisers_give_rosbags_bytes_and_objects(
    cache_dir: Path, sample_logs: SampleLogs, monkeypatch: pytest.MonkeyPatch
) -> None:
    with LogReader(sample_logs.log(5, 2, task=True)) as reader:
        messages = list(reader.messages())
    stores = []
    for compile_lines in (utils.compile_lines, serdecache._compile_lines):
        types = _store(compile_lines, monkeypatch)
        stores.append(types)
        decoded = [types.deserialize_cdr(m.raw, m.msgtype) for m in messages]
        for message, msg in zip(messages, decoded, strict=True):
            assert bytes(types.serialize_cdr(msg, message.msgtype)) == bytes(message.raw)
            ros1_bytes = types.cdr_to_ros1(message.raw, message.msgtype)
            assert types.ros1_to_cdr(ros1_bytes, message.msgtype) == message.raw
    assert serdecache._new  # the second store compiled through the table
    serdecache._save()
    (saved,) = cache_dir.glob("serde-*.marshal")
    keys = set(serdecache._new)
    serdecache._codes.clear()
    serdecache._new.clear()
    serdecache._load()
    assert set(serdecache._codes) == keys
    third = _store(serdecache._compile_lines, monkeypatch)  # now from the file: nothing compiled
    for message in messages:
        msg = third.deserialize_cdr(message.raw, message.msgtype)
        assert bytes(third.serialize_cdr(msg, message.msgtype)) == bytes(message.raw)
        theirs = stores[0].deserialize_cdr(message.raw, message.msgtype)
        assert repr(msg).split("(", 1)[1] == repr(theirs).split("(", 1)[1]
    assert not serdecache._new
    assert saved.stat().st_size > 0


def test_a_damaged_cache_file_is_compiled_around(cache_dir: Path) -> None:
    (cache_dir / serdecache._name()).write_bytes(b"\x00not marshal")
    serdecache._load()
    assert serdecache._codes == {}
    module = serdecache._compile_lines(["def answer():", "    return 41 + 1"])
    assert module.answer() == 42
    serdecache._save()  # the damaged file is replaced by a good one
    assert len(serdecache._read(cache_dir / serdecache._name())) == 1
