"""``tpi-logs plan`` as a user meets it: the console script in a subprocess, real files."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from tests.commands import tpi, tpi_process
from tpi_logs.logs import LogReader, LogWriter
from tpi_logs.store import TemplateStore

pytestmark = pytest.mark.slow  # end-to-end: whole commands


def fails_cleanly(result: subprocess.CompletedProcess[str], problem: str) -> None:
    """Exit 1, one line on stderr naming the problem, nothing on stdout, no traceback."""
    assert result.returncode == 1, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert problem in lines[0], lines[0]


def test_plan_prints_a_summary_and_writes_beside_the_task(
    samples: dict[str, Path], store: Path, tmp_path: Path
) -> None:
    task = tmp_path / "task.mcap"
    task.write_bytes(samples["task_exp5_subj02.mcap"].read_bytes())
    rrd = tmp_path / "plan.rrd"
    result = tpi("plan", "--task", task, "--store", store, "--route", "single-pass",
                 "--save-rrd", rrd)  # fmt: skip
    assert result.returncode == 0, result.stderr
    out = tmp_path / "task.planned.mcap"
    for text in ("template ", "score", "k: left", "IPA iterations", "epipolar", f"wrote {out}"):
        assert text in result.stdout, result.stdout
    with LogReader(out) as reader:
        assert "/tpi/plan/info" in reader.topics
    assert rrd.stat().st_size > 0
    again = tpi("plan", "--task", task, "--store", store)
    fails_cleanly(again, "exists (use --force")


def test_bad_input_gives_one_line_and_no_output(
    samples: dict[str, Path], store: Path, tmp_path: Path
) -> None:
    task = samples["task_exp5_subj02.mcap"]
    out = tmp_path / "out.mcap"
    fails_cleanly(
        tpi("plan", "--task", task, "--store", tmp_path / "none.sqlite", "--out", out),
        "no template store",
    )
    with TemplateStore(tmp_path / "empty.sqlite"):
        pass
    fails_cleanly(
        tpi("plan", "--task", task, "--store", tmp_path / "empty.sqlite", "--out", out), "empty"
    )
    left_only = tmp_path / "left_only.mcap"
    with LogReader(task) as reader, LogWriter(left_only, reader.format) as writer:
        for message in reader.messages():
            if "/right/" not in message.topic:
                writer.write_raw(message)
    fails_cleanly(
        tpi("plan", "--task", left_only, "--store", store, "--out", out), "no stereo pair"
    )
    no_info = tmp_path / "no_info.mcap"
    with LogReader(task) as reader, LogWriter(no_info, reader.format) as writer:
        for message in reader.messages():
            if "camera_info" not in message.topic:
                writer.write_raw(message)
    fails_cleanly(tpi("plan", "--task", no_info, "--store", store, "--out", out), "calibration")
    fails_cleanly(
        tpi("plan", "--task", task, "--store", store, "--template", "ffff", "--out", out), "ffff"
    )
    fails_cleanly(
        tpi("plan", "--task", task, "--store", store, "--space", "moon", "--out", out), "--space"
    )
    leftovers = [p.name for p in tmp_path.iterdir() if "out" in p.name]
    assert leftovers == []  # neither the output nor a temporary file of it


def test_plan_loads_neither_numba_nor_scipy_nor_pydantic_nor_numpy_ma(
    samples: dict[str, Path], store: Path, tmp_path: Path
) -> None:
    """A short plan pays for none of them (``-X importtime`` lists every module imported)."""
    out = tmp_path / "out.mcap"
    task = samples["task_exp5_subj02.mcap"]
    for space in ("image", "world"):
        result = tpi_process(
            "plan", "--task", task, "--store", store, "--out", out, "--force", "--space", space,
            env={"PYTHONPROFILEIMPORTTIME": "1"},
        )  # fmt: skip
        assert result.returncode == 0, result.stderr
        assert f"wrote {out}" in result.stdout
        loaded = {line.rsplit("|", 1)[-1].strip() for line in result.stderr.splitlines()}
        assert "tpi_logs.planning.run" in loaded
        heavy = {m for m in loaded if m.split(".")[0] in ("numba", "scipy", "pydantic")}
        heavy |= {m for m in loaded if m.split(".")[:2] == ["numpy", "ma"]}  # np.median, np.unique
        heavy |= {"tomllib", "multiprocessing", "tpi_logs.ingest.run"} & loaded  # no --config, pool
        assert not heavy, sorted(heavy)[:5]
