"""Fixtures of the whole suite: rerun kept quiet; sample-world logs and stores, once per session.

``sample_logs`` hands out real logs of the sample world. The committed ones (``sample_logs/``, which
``tests/sample/test_record.py`` regenerates bit for bit) are copied, everything else is written by
the sample recorder on first use; either way each log exists once per session, in a session folder,
so a test may read but never change it. ``sample_logs.store`` builds real template stores from
them, ingesting each demonstration once however many stores hold it.
"""

from __future__ import annotations

import functools
import shutil
from collections.abc import Iterable
from pathlib import Path

import pytest

from tpi_logs.ingest.build import read_log, template_of
from tpi_logs.logs.formats import LogFormat
from tpi_logs.sample.record import log_name, write_log
from tpi_logs.sample.world import Demonstration, make_demonstration
from tpi_logs.store import TemplateStore
from tpi_logs.template import Template

SAMPLE_LOGS = Path(__file__).resolve().parents[1] / "sample_logs"
"""The committed sample logs (seed 0, JPEG frames)."""

Key = tuple[int, int]
"""(experiment, subject) of a sample demonstration."""


@pytest.fixture(autouse=True)
def _quiet_rerun(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Rerun writes nothing outside the test's temporary folder and sends no analytics."""
    monkeypatch.setenv("RERUN_ANALYTICS", "false")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))


@functools.cache
def demonstration(experiment: int, subject: int) -> Demonstration:
    """The sample world's demonstration (seed 0), made once per session."""
    return make_demonstration(experiment, subject)


class SampleLogs:
    """Sample-world logs in a session folder, each written (or copied) once, on first use."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self._logs: dict[tuple[int, int, LogFormat, bool, bool], Path] = {}
        self._templates: dict[Path, Template] = {}

    def log(
        self,
        experiment: int,
        subject: int,
        fmt: LogFormat | str = LogFormat.MCAP,
        *,
        task: bool = False,
        compressed: bool = True,
    ) -> Path:
        """The demonstration (or with ``task`` its task log) of ``experiment``/``subject``."""
        fmt = LogFormat(fmt)
        key = (experiment, subject, fmt, task, compressed)
        if key not in self._logs:
            name = log_name(experiment, subject, fmt, task=task)
            path = self.root / (fmt.value + ("" if compressed else "-raw")) / name
            committed = SAMPLE_LOGS / name
            if compressed and committed.exists():
                path.parent.mkdir(parents=True, exist_ok=True)
                if committed.is_dir():
                    shutil.copytree(committed, path)
                else:
                    shutil.copyfile(committed, path)
            else:
                demo = demonstration(experiment, subject)
                write_log(path, demo, fmt, task=task, compressed=compressed)
            self._logs[key] = path
        return self._logs[key]

    def folder(self, name: str, keys: Iterable[Key]) -> Path:
        """A folder ``name`` holding copies of the MCAP demonstrations of ``keys``."""
        folder = self.root / "folders" / name
        folder.mkdir(parents=True)
        for experiment, subject in keys:
            shutil.copyfile(
                self.log(experiment, subject), folder / log_name(experiment, subject, "mcap")
            )
        return folder

    def template(self, experiment: int, subject: int) -> Template:
        """The template ingest makes of the MCAP demonstration, read once per session."""
        path = self.log(experiment, subject)
        if path not in self._templates:
            self._templates[path], _ = template_of(read_log(path))
        return self._templates[path]

    def store(self, path: Path, keys: Iterable[Key]) -> Path:
        """A real store at ``path`` with the templates of ``keys``, added in that order."""
        path.parent.mkdir(parents=True, exist_ok=True)
        with TemplateStore(path) as store:
            for experiment, subject in keys:
                assert store.add(self.template(experiment, subject)).created
        return path


@pytest.fixture(scope="session")
def sample_logs(tmp_path_factory: pytest.TempPathFactory) -> SampleLogs:
    """The session's sample logs (see ``SampleLogs``)."""
    return SampleLogs(tmp_path_factory.mktemp("sample_logs"))
