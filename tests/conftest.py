"""Fixtures of the whole suite: rerun kept quiet; sample-world logs and stores, once per session.

``sample_logs`` hands out real logs of the sample world. The committed ones (``sample_logs/``, which
``tests/sample/test_record.py`` regenerates bit for bit) are copied, everything else is written by
the sample recorder on first use; either way each log exists once per run, in a folder that the
pytest-xdist workers share (each log written by one worker under a file lock, into a temporary
name renamed into place), so a test may read but never change it. ``sample_logs.store`` builds
real template stores from them, ingesting each demonstration once per worker however many stores
hold it. Hypothesis runs derandomized (the ``suite`` profile).
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import importlib
import os
import shutil
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

from tpi_logs import compiled
from tpi_logs.ingest.build import read_log, template_of
from tpi_logs.logs.formats import LogFormat
from tpi_logs.sample.record import log_name, write_logs
from tpi_logs.sample.world import Demonstration, make_demonstration
from tpi_logs.store import TemplateStore
from tpi_logs.template import Template
from tpi_logs.vision.markers import detect_markers

SAMPLE_LOGS = Path(__file__).resolve().parents[1] / "sample_logs"
"""The committed sample logs (seed 0, JPEG frames)."""

Key = tuple[int, int]
"""(experiment, subject) of a sample demonstration."""

settings.register_profile("suite", derandomize=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "suite"))
"""Property tests draw the same examples on every run (a red CI names a change, not a draw);
``HYPOTHESIS_PROFILE=default`` lets them search new ones."""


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


@functools.cache
def load_marker_kernel() -> None:
    """Load (on a cold numba cache: compile) the compiled marker kernel in this process, so every
    log read here takes it (``vision.markers.kernel_pays``), as a process ingesting several logs
    does, instead of its numpy twin: the same positions bit for bit (``tests/vision/test_blobs.py``)
    at about 2.3x the CPU per frame."""
    detect_markers(np.zeros((240, 320, 3), np.uint8))


KERNEL_MODULES = (
    "tpi_logs.imitation.kernels",
    "tpi_logs.imitation.correspond_kernels",
    "tpi_logs.vision.blobs",
    "tpi_logs.evaluation.kernels",
)
"""The compiled kernels' modules, in two halves of about equal compile time (~25 s of CPU each
on a cold cache: the planner's, then the marker kernel and the study's)."""


WHOLE_RUN = 300
"""Tests in a run from which on ``_kernels_in_numbas_cache`` loads every kernel first: a run of
most of the suite needs them all; a smaller one loads only what its tests call."""


@pytest.fixture(scope="session", autouse=True)
def _kernels_in_numbas_cache(request: pytest.FixtureRequest) -> None:
    """Every compiled kernel loaded in this process, and so in numba's cache, before the first
    test: each pytest-xdist worker compiles its share first (worker k starts at half k mod 2
    of ``KERNEL_MODULES``) and then loads the rest, waiting for the worker that compiles it
    (``compiled.compile_lock``, one per module). So no test runs a kernel's numpy twin while the
    kernel compiles in the background, and no command a test starts compiles, which would
    otherwise happen in the command a test times or kills (``tests/faults/test_kill.py``)."""
    if len(request.session.items) < WHOLE_RUN:
        return
    k = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw") or 0)
    half = len(KERNEL_MODULES) // 2
    start = (k % 2) * half
    for name in KERNEL_MODULES[start:] + KERNEL_MODULES[:start]:
        if name == "tpi_logs.vision.blobs":
            load_marker_kernel()  # its kernels compile at their first call, each under the lock
            continue
        module = importlib.import_module(name)
        with compiled.compile_lock(name):
            module._warm_up()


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
        return self.logs(experiment, subject, [fmt], task=task, compressed=compressed)[fmt]

    def logs(
        self,
        experiment: int,
        subject: int,
        fmts: Iterable[LogFormat | str],
        *,
        task: bool = False,
        compressed: bool = True,
    ) -> dict[LogFormat, Path]:
        """``log`` in each of ``fmts``; those recorded here (not copied) are recorded together,
        from one rendering (``write_logs``)."""
        paths = {}
        for fmt in map(LogFormat, fmts):
            name = log_name(experiment, subject, fmt, task=task)
            paths[fmt] = self.root / (fmt.value + ("" if compressed else "-raw")) / name
        todo = [f for f in paths if (experiment, subject, f, task, compressed) not in self._logs]
        if todo:
            locks = self.root / ".locks"  # beside the logs' folders, never in them
            locks.mkdir(exist_ok=True)
            with contextlib.ExitStack() as held:
                for fmt in sorted(todo, key=lambda f: f.value):  # one order: no two workers
                    path = paths[fmt]  # each holding a lock the other waits for
                    path.parent.mkdir(parents=True, exist_ok=True)
                    lock = held.enter_context(open(locks / f"{path.parent.name}-{path.name}", "w"))
                    fcntl.flock(lock, fcntl.LOCK_EX)  # another worker may be writing it
                missing = {f: paths[f] for f in todo if not paths[f].exists()}
                if missing:
                    self._write(missing, experiment, subject, task=task, compressed=compressed)
            for fmt in todo:
                self._logs[(experiment, subject, fmt, task, compressed)] = paths[fmt]
        return paths

    @staticmethod
    def _write(
        paths: dict[LogFormat, Path], experiment: int, subject: int, *, task: bool, compressed: bool
    ) -> None:
        """Copy the committed logs, record the others (together), each under a temporary name
        renamed to its path."""
        partial, record = {}, {}
        for fmt, path in paths.items():
            scratch = path.parents[1] / f".partial-{os.getpid()}" / path.parent.name
            scratch.mkdir(parents=True, exist_ok=True)
            partial[fmt] = scratch / path.name  # the real name: a bag names its files after it
            committed = SAMPLE_LOGS / path.name
            if compressed and committed.exists():
                copy = shutil.copytree if committed.is_dir() else shutil.copyfile
                copy(committed, partial[fmt])
            else:
                record[fmt] = partial[fmt]
        if record:
            demo = demonstration(experiment, subject)
            write_logs(record, demo, task=task, compressed=compressed)
        for fmt, path in paths.items():
            partial[fmt].rename(path)

    def folder(self, name: str, keys: Iterable[Key]) -> Path:
        """A folder ``name`` holding copies of the MCAP demonstrations of ``keys``."""
        folder = self.root / f"folders-{os.getpid()}" / name
        folder.mkdir(parents=True)
        for experiment, subject in keys:
            shutil.copyfile(
                self.log(experiment, subject), folder / log_name(experiment, subject, "mcap")
            )
        return folder

    def template(self, experiment: int, subject: int) -> Template:
        """The template ingest makes of the MCAP demonstration, read once per session (with the
        compiled marker kernel, ``load_marker_kernel``)."""
        path = self.log(experiment, subject)
        if path not in self._templates:
            load_marker_kernel()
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
    """The run's sample logs (see ``SampleLogs``), shared by the pytest-xdist workers."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = tmp_path_factory.getbasetemp().parent / "sample_logs"
        root.mkdir(exist_ok=True)
        return SampleLogs(root)
    return SampleLogs(tmp_path_factory.mktemp("sample_logs"))


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under pytest-xdist (``--dist worksteal``) worker k starts on the k-th slice of the
    collection and an idle worker steals the tail of a busy one's queue, so the last tests to
    run are the slices' tails. The modules that hold ``slow`` tests are therefore dealt out,
    whole and in their own order, to the slices' heads (the one with the most slow tests first,
    each to the slice with the fewest so far), and the other modules fill the rest in their
    order: no minute-long command is left for the end while the other worker idles. The order
    is the same in every worker (xdist requires it); without workers it is left as it is."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if workers < 2 or len(items) < 2 * workers:
        return
    modules: dict[str, list[pytest.Item]] = {}
    for item in items:
        modules.setdefault(item.nodeid.split("::")[0], []).append(item)
    slow = {m: sum(t.get_closest_marker("slow") is not None for t in tests)
            for m, tests in modules.items()}  # fmt: skip
    heads: list[list[pytest.Item]] = [[] for _ in range(workers)]
    weights = [0] * workers
    for module in sorted((m for m in modules if slow[m]), key=lambda m: -slow[m]):
        k = weights.index(min(weights))
        heads[k] += modules[module]
        weights[k] += slow[module]
    quick = [t for m, tests in modules.items() if not slow[m] for t in tests]
    order: list[pytest.Item] = []
    left = len(items)
    for k, head in enumerate(heads):  # xdist deals slice k len(pending) // (workers - k) tests
        size = left // (workers - k)
        take = max(0, size - len(head))
        dealt = head + quick[:take]
        del quick[:take]
        order += dealt
        left -= len(dealt)
    order += quick
    items[:] = order
