"""Fixtures of the reader/writer tests: the contract's messages (``log_entries``)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from log_entries import Entry, contract_messages


@pytest.fixture(scope="session")
def entries() -> list[Entry]:
    """The messages every format test writes, in stamp order."""
    return sorted(contract_messages(), key=lambda e: e.stamp_ns)
