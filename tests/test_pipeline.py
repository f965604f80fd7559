"""``run_demo`` on a tiny real folder of logs: every announced output exists and reads back."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from rerun.chunk import RrdReader

from tests.commands import tpi
from tests.conftest import SampleLogs
from tpi_logs.ingest.run import INGESTED, PRESENT
from tpi_logs.logs.formats import LogFormat
from tpi_logs.logs.read import LogReader
from tpi_logs.pipeline import DemoResult, demo_logs, run_demo
from tpi_logs.store import TemplateStore
from tpi_logs.template import Labels

pytestmark = pytest.mark.slow  # end-to-end: whole commands

MCAP, ROS1, ROS2 = LogFormat.MCAP, LogFormat.ROS1, LogFormat.ROS2


@pytest.fixture(scope="module")
def demo_run(
    sample_logs: SampleLogs, tmp_path_factory: pytest.TempPathFactory
) -> tuple[DemoResult, list[str]]:
    """Experiments 1 and 5 of subject 1, experiment 1 again as ROS 1 and ROS 2 bag, one task."""
    root = tmp_path_factory.mktemp("demo")
    logs = root / "logs"
    logs.mkdir()
    for experiment, subject, fmt, task in (
        (1, 1, MCAP, False),
        (5, 1, MCAP, False),
        (5, 2, MCAP, False),
        (1, 1, ROS1, False),
        (1, 1, ROS2, False),
        (5, 1, MCAP, True),
    ):
        log = sample_logs.log(experiment, subject, fmt, task=task)
        copy = shutil.copytree if log.is_dir() else shutil.copyfile
        copy(log, logs / log.name)
    lines: list[str] = []
    return run_demo(root / "out", logs, echo=lines.append), lines


def test_demo_logs_lists_mcap_first_and_tasks_apart(tmp_path: Path) -> None:
    folder = tmp_path / "logs"
    (folder / "exp1_subj01_ros2").mkdir(parents=True)
    (folder / "exp1_subj01_ros2" / "metadata.yaml").write_text("")
    for name in ("exp1_subj01.bag", "exp1_subj01.mcap", "task_exp1_subj01.mcap", "a.mcap"):
        (folder / name).write_bytes(b"")
    demos, tasks = demo_logs(folder)
    assert [p.name for p in demos] == ["a.mcap", "exp1_subj01.mcap", "exp1_subj01.bag",
                                       "exp1_subj01_ros2"]  # fmt: skip
    assert [p.name for p in tasks] == ["task_exp1_subj01.mcap"]
    assert demo_logs(tmp_path / "missing") == ([], [])


def test_every_announced_output_exists(demo_run: tuple[DemoResult, list[str]]) -> None:
    result, lines = demo_run
    assert not result.generated
    text = "\n".join(lines)
    for path in (result.store, result.planned, result.rrd, result.report):
        assert str(path) in text
    for path in result.outputs:
        assert path.exists() and path.stat().st_size > 0, path


def test_one_template_per_demonstration_and_every_log_accounted_for(
    demo_run: tuple[DemoResult, list[str]],
) -> None:
    result, lines = demo_run
    with TemplateStore(result.store, create=False) as store:
        summaries = store.summaries()
    assert sorted((s.labels.experiment, s.labels.subject) for s in summaries) == [
        (1, 1),
        (5, 1),
        (5, 2),
    ]
    # the first copy in path order is the template's source (the ROS 1 bag sorts first)
    sources = ("exp1_subj01.bag", "exp5_subj01.mcap", "exp5_subj02.mcap")
    assert {s.source for s in summaries} == {str(result.logs / n) for n in sources}
    assert len(result.outcomes) == 5
    made = [o for o in result.outcomes if o.status == INGESTED]
    assert {o.id for o in made} == {s.id for s in summaries}
    copies = [o for o in result.outcomes if o.labels == Labels(1, 1, 1) and o not in made]
    assert {o.path.name for o in copies} == {"exp1_subj01.mcap", "exp1_subj01_ros2"}
    for copy in copies:  # the same demonstration in other formats has the same identity
        assert copy.status == PRESENT
        assert f"  already present: {copy.path}: the same demonstration as " in "\n".join(lines)
    assert lines[1] == "ingesting 5 demonstration logs …"  # each step says what it starts
    assert lines[2] == f"ingested 3 templates from 5 demonstration logs into {result.store}"


def test_planned_log_reads_back_with_the_plan(demo_run: tuple[DemoResult, list[str]]) -> None:
    result, _ = demo_run
    assert result.planned.name == "task_exp5_subj01.planned.mcap"
    with LogReader(result.planned) as reader:
        assert "/tpi/plan/info" in reader.topics
        [info] = [reader.decode(m) for m in reader.messages(["/tpi/plan/info"])]
    with TemplateStore(result.store, create=False) as store:
        used = store.summary(info.template_id).labels
    assert (used.experiment, used.subject) == (5, 2)  # another subject's demonstration, not its own


def test_recording_and_report_open(demo_run: tuple[DemoResult, list[str]]) -> None:
    result, _ = demo_run
    entities = {chunk.entity_path for chunk in RrdReader(result.rrd).stream()}
    assert len(entities) > 3
    report = result.report.read_text()
    assert "## Table I" in report
    assert result.report in result.evaluation_files


def test_the_demo_store_serves_the_evaluate_command(
    demo_run: tuple[DemoResult, list[str]], tmp_path: Path
) -> None:
    """``evaluate --no-plots`` on the demo's store: the demo drew this store's figures already
    (``result.evaluation_files``); this run writes the same study without them."""
    result, _ = demo_run
    out = tmp_path / "report"
    args = ["evaluate", "--out", str(out), "--store", str(result.store), "--no-baseline"]
    done = tpi(*args, "--workers", "1", "--no-plots")
    assert done.returncode == 0, done.stderr
    last = done.stdout.splitlines()[-1]
    assert last.startswith("3 templates x 3 tasks, 9 cells in ")
    assert last.endswith(f"wrote 6 files into {out}")
    report = (out / "report.md").read_text()
    assert "## Table I" in report
    assert "## Figures" not in report and ".png" not in report
    plotted = sorted(p.name for p in result.report.parent.iterdir())  # the demo's evaluation
    assert sorted(p.name for p in out.iterdir()) == [n for n in plotted if not n.endswith(".png")]
    assert len(plotted) - len(list(out.iterdir())) == 13  # its figures
    assert "## Figures" in result.report.read_text()
