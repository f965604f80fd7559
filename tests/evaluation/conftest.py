"""A small real sample set for the evaluation tests: logs written by the sample world, ingested."""

from __future__ import annotations

from pathlib import Path

import pytest

from tpi_logs.ingest.run import FAILED, ingest_paths
from tpi_logs.sample.record import write_log
from tpi_logs.sample.world import make_demonstration

DEMOS = ((1, 1), (1, 2), (4, 1), (4, 2), (5, 1), (5, 2))
"""(experiment, subject) of the demonstrations: straight reaches, warped scenes, a waypoint."""


@pytest.fixture(scope="session")
def demos() -> tuple[tuple[int, int], ...]:
    """The (experiment, subject) pairs in the sample store."""
    return DEMOS


@pytest.fixture(scope="session")
def sample(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """``store`` with the ingested demonstrations, ``logs`` their folder, ``task`` a task log."""
    root = tmp_path_factory.mktemp("evaluation")
    logs = root / "logs"
    for experiment, subject in DEMOS:
        demo = make_demonstration(experiment, subject)
        write_log(logs / f"exp{experiment}_subj{subject:02d}.mcap", demo, "mcap")
    task = write_log(
        root / "tasks" / "task_exp5_subj01.mcap", make_demonstration(5, 1), "mcap", task=True
    )
    store = root / "templates.sqlite"
    outcomes = ingest_paths([logs], store)
    assert not [o.reason for o in outcomes if o.status == FAILED]
    return {"store": store, "logs": logs, "task": task}
