"""A log's embedded definition is held to the contract's before its messages are decoded."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.writer import Writer

from tests.logs.log_entries import contract_messages
from tpi_logs.errors import LogError
from tpi_logs.logs import LogReader
from tpi_logs.logs.schemas import msgdef, typestore

DEMO_INFO = "tpi_msgs/msg/DemoInfo"


def _log(path: Path, definition: str) -> Path:
    """An MCAP file (mcap's own writer) with one DemoInfo whose schema embeds ``definition``."""
    (message,) = [e.message for e in contract_messages() if e.msgtype == DEMO_INFO]
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2")
        schema = writer.register_schema(DEMO_INFO, "ros2msg", definition.encode())
        channel = writer.register_channel("/tpi/demo_info", "cdr", schema)
        data = bytes(typestore().serialize_cdr(message, DEMO_INFO))
        writer.add_message(channel, log_time=1, data=data, publish_time=1)
        writer.finish()
    return path


def _decode(path: Path) -> object:
    with LogReader(path) as reader:
        (message,) = reader.messages()
        return reader.decode(message)


def test_the_contracts_own_text_decodes(tmp_path: Path) -> None:
    assert _decode(_log(tmp_path / "own.mcap", msgdef(DEMO_INFO))).experiment == 3


def test_another_text_with_the_same_fields_decodes(tmp_path: Path) -> None:
    """Comments and blank lines differ, the fields do not: parsed, compared, accepted."""
    text = "# written by another tool\n\n" + msgdef(DEMO_INFO).replace("\n", "\n\n", 1)
    assert text != msgdef(DEMO_INFO)
    assert _decode(_log(tmp_path / "commented.mcap", text)).subject == 2


def test_a_definition_with_other_fields_is_refused(tmp_path: Path) -> None:
    text = "int32 extra\n" + msgdef(DEMO_INFO)
    with pytest.raises(LogError, match="definition of tpi_msgs/msg/DemoInfo differs"):
        _decode(_log(tmp_path / "other.mcap", text))
