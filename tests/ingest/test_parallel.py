"""Several logs read in worker processes: the same store as one by one, a dying worker costs
only its own log.

The logs: demonstration (5, 2), a task scene, and the demonstration (1, 1)'s first 30 frames
(``short``) as an MCAP and as a ROS 1 bag (rosbags' writer): what is checked is where each log
is read and what the store ends with, at any length of the logs."""

import os
from pathlib import Path

import numpy as np
import pytest

from tests.foreign import write_log
from tests.ingest.conftest import Short
from tpi_logs.ingest import run
from tpi_logs.ingest.run import FAILED, INGESTED, SKIPPED, ingest_paths
from tpi_logs.store import TemplateStore


def _stored(path: Path) -> dict[str, object]:
    with TemplateStore(path) as store:
        return {s.id: store.get(s.id) for s in store.summaries()}


@pytest.fixture(scope="module")
def logs(logs: dict[str, Path], short: Short, tmp_path_factory) -> dict[str, Path]:
    """``exp5`` and ``task`` of the session's logs; ``mcap`` and ``ros1``: ``short``."""
    source = short.source
    bag = write_log(tmp_path_factory.mktemp("ros1") / "exp1_subj01.bag", source.records, "ros1",
                    source.store)  # fmt: skip
    return {"exp5": logs["exp5"], "task": logs["task"], "mcap": short.log, "ros1": bag}


def test_workers_fill_the_store_as_one_process_does(logs, tmp_path):
    inputs = [logs["exp5"], logs["task"], logs["mcap"], logs["ros1"]]
    alone = ingest_paths(inputs, tmp_path / "one.sqlite", jobs=1)
    seen: list[tuple[str, int]] = []
    parallel = ingest_paths(
        inputs, tmp_path / "two.sqlite", jobs=2, on_start=lambda p, i, n: seen.append((p.name, i))
    )
    summary = [(o.path, o.status, o.id, o.steps, o.warnings) for o in alone]
    assert [(o.path, o.status, o.id, o.steps, o.warnings) for o in parallel] == summary
    by_name = {o.path.name: o.status for o in parallel}
    assert by_name[logs["task"].name] == SKIPPED and by_name[logs["exp5"].name] == INGESTED
    assert seen == [(o.path.name, i) for i, o in enumerate(parallel)]
    one, two = _stored(tmp_path / "one.sqlite"), _stored(tmp_path / "two.sqlite")
    assert one.keys() == two.keys() and len(one) >= 2
    for key, template in one.items():
        other = two[key]
        assert other.provenance == template.provenance
        np.testing.assert_array_equal(other.path_3d, template.path_3d)
        for cam, path in template.paths.items():
            np.testing.assert_array_equal(other.paths[cam], path)


_READ = run._read


def _crashing(path, config, progress=None, compiled=None):
    if path == _crashing.doomed:
        os._exit(70)
    return _READ(path, config, progress, compiled)


def test_a_worker_that_dies_fails_only_its_log(logs, tmp_path, monkeypatch):
    """Fault injection: reading one log kills its worker process outright (as a crashing decoder
    would); the other logs are ingested, that one is FAILED with a reason."""
    doomed = logs["mcap"]
    monkeypatch.setattr(run, "_read", _crashing)  # the forked workers inherit both
    monkeypatch.setattr(_crashing, "doomed", doomed, raising=False)
    outcomes = ingest_paths([logs["exp5"], doomed, logs["ros1"]], tmp_path / "s.sqlite", jobs=2)
    status = {o.path: (o.status, o.reason) for o in outcomes}
    assert status[doomed] == (FAILED, "cannot be read (the reading process crashed)")
    assert status[logs["exp5"]][0] == status[logs["ros1"]][0] == INGESTED
    assert len(_stored(tmp_path / "s.sqlite")) == 2


def test_jobs_below_one_is_refused(logs, tmp_path):
    with pytest.raises(run.TpiError, match="jobs must be at least 1"):
        ingest_paths([logs["exp5"]], tmp_path / "s.sqlite", jobs=0)
