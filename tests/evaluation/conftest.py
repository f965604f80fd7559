"""A small real sample set for the evaluation tests: sample logs, ingested (tests/conftest.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import SampleLogs

DEMOS = ((1, 1), (1, 2), (4, 1), (4, 2), (5, 1), (5, 2))
"""(experiment, subject) of the demonstrations: straight reaches, warped scenes, a waypoint."""


@pytest.fixture(scope="session")
def demos() -> tuple[tuple[int, int], ...]:
    """The (experiment, subject) pairs in the sample store."""
    return DEMOS


@pytest.fixture(scope="session")
def sample(sample_logs: SampleLogs, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """``store`` with the ingested demonstrations, ``logs`` their folder, ``task`` a task log."""
    root = tmp_path_factory.mktemp("evaluation")
    return {
        "store": sample_logs.store(root / "templates.sqlite", DEMOS),
        "logs": sample_logs.folder("evaluation", DEMOS),
        "task": sample_logs.log(5, 1, task=True),
    }
