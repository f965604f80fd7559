"""kill -9 (and SIGTERM) at random points of ingest, plan and evaluate, as the user runs them.

Each command runs in a subprocess carrying a token in its environment, which every process it
starts inherits; after the kill no process may carry it (no orphaned workers), the outputs are
whole or absent (never partial, never a mix of two runs), the store passes SQLite's integrity
check and every template in it loads, and what the killed run left is recognisably its own
(the next run's cleaning removes it; ingest is run again to the end to show it, through the
console entry point in this process: only the killed run needs a process of its own).
The kill points are drawn from a seeded generator over the command's own measured run time.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.commands import tpi
from tests.conftest import SampleLogs
from tpi_logs.atomic import clean_leftovers
from tpi_logs.evaluation.command import MANIFEST
from tpi_logs.logs.read import LogReader
from tpi_logs.store import TemplateStore

pytestmark = pytest.mark.slow
SEEDS = (0, 1, 2)
INGESTED = ((1, 1), (2, 1))
"""The demonstrations ingest is killed on: two logs, read by two worker processes."""
MARK = "TPI_LOGS_FAULT_TOKEN"


def start(args: list[str], cwd: Path, token: str) -> subprocess.Popen[bytes]:
    env = {**os.environ, MARK: token, "RERUN_ANALYTICS": "false"}
    return subprocess.Popen(
        [sys.executable, "-m", "tpi_logs", *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )


def carrying(token: str) -> list[int]:
    """Live processes whose environment holds the token."""
    needle = f"{MARK}={token}".encode()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if needle in (entry / "environ").read_bytes().split(b"\0"):
                status = (entry / "status").read_text()
                if "State:\tZ" not in status:
                    found.append(int(entry.name))
        except OSError:
            continue
    return found


def assert_no_orphans(token: str, within: float = 15.0) -> None:
    deadline = time.monotonic() + within
    while carrying(token) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = carrying(token)
    for pid in left:  # do not leak them into the rest of the suite
        os.kill(pid, signal.SIGKILL)
    assert left == [], f"orphaned processes of the killed run: {left}"


def run_to_end(args: list[str], cwd: Path, token: str) -> float:
    clock = time.monotonic()
    proc = start(args, cwd, token)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err.decode()
    return time.monotonic() - clock


def kill_at(args: list[str], cwd: Path, token: str, delay: float, sig: int) -> int:
    proc = start(args, cwd, token)
    try:
        proc.wait(timeout=delay)
    except subprocess.TimeoutExpired:
        proc.send_signal(sig)
    proc.communicate(timeout=120)
    return proc.returncode


def temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob("*") if ".tpi-tmp-" in p.name)


def assert_leftovers_are_ours(folder: Path) -> None:
    """What a killed run left is recognisably its own: the next run's cleaning removes it all."""
    clean_leftovers(folder)
    for sub in folder.rglob("*"):
        if sub.is_dir():
            clean_leftovers(sub)
    assert temporaries(folder) == []


def store_is_consistent(path: Path) -> int:
    """The number of templates; asserts SQLite's integrity check and that each loads whole."""
    with sqlite3.connect(path) as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    with TemplateStore(path, create=False) as store:
        return len(store.load_all())


@pytest.fixture(scope="module")
def logs(sample_logs: SampleLogs) -> Path:
    return sample_logs.folder("kill-ingest", INGESTED)


@pytest.fixture(scope="module")
def ingest_seconds(logs: Path, tmp_path_factory: pytest.TempPathFactory) -> float:
    work = tmp_path_factory.mktemp("ingest-timing")
    return run_to_end(["ingest", str(logs), "--store", str(work / "s.sqlite")], work, "timing")


@pytest.mark.parametrize("seed", SEEDS)
def test_kill_ingest(logs: Path, ingest_seconds: float, tmp_path: Path, seed: int) -> None:
    store = tmp_path / "store" / "templates.sqlite"
    args = ["ingest", str(logs), "--store", str(store)]
    delay = np.random.default_rng(seed).uniform(0.1, ingest_seconds)
    token = f"ingest-{seed}-{os.getpid()}"
    kill_at(args, tmp_path, token, delay, signal.SIGKILL)
    assert_no_orphans(token)
    if store.exists():
        assert store_is_consistent(store) <= len(INGESTED)
    again = tpi(*args, cwd=tmp_path)  # the next run (here in this process) completes the store
    assert again.returncode == 0, again.stderr
    assert store_is_consistent(store) == len(INGESTED)
    assert temporaries(store.parent) == []


@pytest.fixture(scope="module")
def planning(sample_logs: SampleLogs, tmp_path_factory: pytest.TempPathFactory) -> tuple:
    work = tmp_path_factory.mktemp("plan-timing")
    store = sample_logs.store(work / "s.sqlite", [(1, 1), (5, 1)])
    task = sample_logs.log(5, 2, task=True)
    args = ["plan", "--task", str(task), "--store", str(store)]
    seconds = run_to_end([*args, "--out", str(work / "t.mcap")], work, "timing")
    return args, seconds


@pytest.mark.parametrize("seed", SEEDS)
def test_kill_plan(planning: tuple, tmp_path: Path, seed: int) -> None:
    args, seconds = planning
    out = tmp_path / "out" / "planned.mcap"
    delay = np.random.default_rng(seed).uniform(0.1, seconds)
    token = f"plan-{seed}-{os.getpid()}"
    kill_at([*args, "--out", str(out)], tmp_path, token, delay, signal.SIGKILL)
    assert_no_orphans(token)
    if out.exists():  # then it is whole: it reads to the end and holds the plan
        with LogReader(out) as reader:
            assert any(t.startswith("/tpi/plan") for t in reader.topics)
            assert sum(1 for _ in reader.messages()) > 0
    assert_leftovers_are_ours(out.parent)


def _digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir()}


@pytest.fixture(scope="module")
def evaluation(sample_logs: SampleLogs, tmp_path_factory: pytest.TempPathFactory) -> tuple:
    """(args, run time by ``plots``, a complete evaluation with figures). Each killed run draws
    its kill point from the measured run time of its own kind: with figures (a figure pool of
    two workers besides the study's two; the figures are most of the run) or ``--no-plots``."""
    work = tmp_path_factory.mktemp("evaluate-timing")
    store = sample_logs.store(work / "s.sqlite", [(1, 1), (2, 1), (5, 1)])
    args = ["evaluate", "--store", str(store), "--workers", "2", "--no-baseline"]
    seconds = {}
    for plots in (True, False):
        out = ["--out", str(work / f"ev-{plots}")]
        seconds[plots] = run_to_end([*args, *_plotting(plots), *out], work, "timing")
    return args, seconds, work / "ev-True"


def _plotting(plots: bool) -> list[str]:
    return [] if plots else ["--no-plots"]


def _whole_evaluation(folder: Path, old: dict[str, str], cells: int) -> None:
    """The folder is the complete old set, byte for byte, or a complete new one."""
    files = _digests(folder)
    if files == old:
        return
    listed = set(json.loads((folder / MANIFEST).read_text())["files"])
    assert set(files) == listed | {MANIFEST}
    assert (folder / "cells.jsonl").read_text().count("\n") == cells


@pytest.mark.parametrize(("seed", "plots"), [(0, True), (1, False), (2, False)])
def test_kill_evaluate(evaluation: tuple, tmp_path: Path, seed: int, plots: bool) -> None:
    """Seed 0 kills a run with its figure pool alive, 64 % into it (measured: the rows are in and
    the figures being drawn); seeds 1 and 2 kill ``--no-plots`` runs, 51 % and 26 % into them."""
    args, timed, reference = evaluation
    args, seconds = [*args, *_plotting(plots)], timed[plots]
    out = tmp_path / "ev"
    token = f"evaluate-{seed}-{os.getpid()}"
    shutil.copytree(reference, out)  # an earlier complete evaluation
    old = _digests(out)
    cells = (out / "cells.jsonl").read_text().count("\n")
    assert cells == (reference / "cells.jsonl").read_text().count("\n") > 0
    delay = np.random.default_rng(seed).uniform(0.1, seconds)
    kill_at([*args, "--out", str(out), "--force"], tmp_path, token, delay, signal.SIGKILL)
    assert_no_orphans(token)  # the pool's workers died with it
    _whole_evaluation(out, old, cells)
    assert_leftovers_are_ours(tmp_path)


@pytest.mark.parametrize(("sig", "plots"), [(signal.SIGTERM, True), (signal.SIGINT, False)])
def test_stopping_evaluate_stops_its_workers_and_removes_its_temporaries(
    evaluation: tuple, tmp_path: Path, sig: int, plots: bool
) -> None:
    """SIGTERM stops a run with its figure pool alive, SIGINT a ``--no-plots`` run."""
    args, timed, _ = evaluation
    args, seconds = [*args, *_plotting(plots)], timed[plots]
    token = f"evaluate-{sig}-{os.getpid()}"
    out = tmp_path / "ev"
    clock = time.monotonic()
    code = kill_at([*args, "--out", str(out)], tmp_path, token, max(1.0, seconds / 2), sig)
    assert time.monotonic() - clock < seconds / 2 + 30
    assert_no_orphans(token, within=10)
    if code != 0:  # stopped before the end: nothing of it remains
        assert not out.exists()
    assert temporaries(tmp_path) == []
