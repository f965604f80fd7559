"""Real sample logs and a real template store, written once per session by the real libraries.

Templates: the demonstrations of subject 1 in experiments 1 and 5. Tasks: subject 2's
demonstrations (a demonstration is a valid task whose human path gives metrics) and its
experiment-5 task log (the arm at rest) in every log format.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tpi_logs.ingest.run import INGESTED, ingest_paths
from tpi_logs.logs.write import LogFormat
from tpi_logs.sample.record import log_name, write_log
from tpi_logs.sample.world import make_demonstration


@pytest.fixture(autouse=True)
def _quiet_rerun(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("RERUN_ANALYTICS", "false")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))


@pytest.fixture(scope="session")
def samples(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """name → path: ``exp1_subj01`` … demonstrations (MCAP) and ``task_exp5_subj02.<fmt>``."""
    root = tmp_path_factory.mktemp("samples")
    out: dict[str, Path] = {}
    for experiment in (1, 5):
        for subject in (1, 2):
            demo = make_demonstration(experiment, subject)
            name = f"exp{experiment}_subj{subject:02d}"
            out[name] = write_log(root / log_name(experiment, subject, "mcap"), demo, "mcap")
    task = make_demonstration(5, 2)
    for fmt in LogFormat:
        folder = root / fmt.value
        folder.mkdir()
        path = folder / log_name(5, 2, fmt, task=True)
        out[f"task_exp5_subj02.{fmt.value}"] = write_log(path, task, fmt, task=True)
    return out


@pytest.fixture(scope="session")
def store(samples: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real store holding the templates of subject 1 (experiments 1 and 5)."""
    path = tmp_path_factory.mktemp("store") / "templates.sqlite"
    outcomes = ingest_paths([samples["exp1_subj01"], samples["exp5_subj01"]], path)
    assert [o.status for o in outcomes] == [INGESTED, INGESTED], [o.reason for o in outcomes]
    return path
