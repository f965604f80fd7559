"""Real sample logs and a real template store for the planning tests (see ``tests/conftest.py``).

Templates: the demonstrations of subject 1 in experiments 1 and 5. Tasks: subject 2's
demonstrations (a demonstration is a valid task whose human path gives metrics) and its
experiment-5 task log (the arm at rest) in every log format.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import SampleLogs
from tpi_logs.logs.formats import LogFormat


@pytest.fixture(scope="session")
def samples(sample_logs: SampleLogs) -> dict[str, Path]:
    """name → path: ``exp1_subj01`` … demonstrations (MCAP) and ``task_exp5_subj02.<fmt>``."""
    out = {
        f"exp{experiment}_subj{subject:02d}": sample_logs.log(experiment, subject)
        for experiment in (1, 5)
        for subject in (1, 2)
    }
    for fmt, path in sample_logs.logs(5, 2, LogFormat, task=True).items():  # one rendering
        out[f"task_exp5_subj02.{fmt.value}"] = path
    return out


@pytest.fixture(scope="session")
def store(sample_logs: SampleLogs, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real store holding the templates of subject 1 (experiments 1 and 5)."""
    path = tmp_path_factory.mktemp("store") / "templates.sqlite"
    return sample_logs.store(path, [(1, 1), (5, 1)])
