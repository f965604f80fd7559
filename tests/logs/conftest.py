"""Fixtures of the reader/writer tests: the contract's messages (``log_entries``)."""

from __future__ import annotations

import pytest

from tests.logs.log_entries import Entry, contract_messages


@pytest.fixture(scope="session")
def entries() -> list[Entry]:
    """The messages every format test writes, in stamp order."""
    return sorted(contract_messages(), key=lambda e: e.stamp_ns)
