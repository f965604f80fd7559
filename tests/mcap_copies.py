"""Copying an MCAP file's channels with mcap's own writer, for tests that rewrite a sample log
the way another recorder would (out of order, with attachments, other publish times)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from mcap.writer import IndexType
from mcap.writer import Writer as McapWriter

STREAMING: dict[str, Any] = {
    "index_types": IndexType.NONE,
    "repeat_channels": False,
    "repeat_schemas": False,
    "use_statistics": False,
    "use_summary_offsets": False,
}
"""mcap ``Writer`` options of a streaming recorder: no index, no summary section."""


class ChannelCopies:
    """The source's schemas and channels registered in ``writer`` as its messages need them."""

    def __init__(self, writer: McapWriter) -> None:
        self.writer = writer
        self._schemas: dict[int, int] = {}
        self._channels: dict[int, int] = {}

    def channel(self, schema: Any, channel: Any, metadata: Mapping[str, str] | None = None) -> int:
        """The writer's channel id for a source ``channel`` (and its ``schema``), registered on
        first use with ``metadata`` (default: none)."""
        if channel.id not in self._channels:
            if schema.id not in self._schemas:
                self._schemas[schema.id] = self.writer.register_schema(
                    schema.name, schema.encoding, schema.data
                )
            self._channels[channel.id] = self.writer.register_channel(
                channel.topic,
                channel.message_encoding,
                self._schemas[schema.id],
                dict(metadata or {}),
            )
        return self._channels[channel.id]
