"""The cross-validation study on real logs: self-mappings, grouping, Dask = local, edge cases."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tpi_logs.errors import TpiError
from tpi_logs.evaluation.baseline import LinearDMP
from tpi_logs.evaluation.cases import StudyOptions, cases_of_templates
from tpi_logs.evaluation.cells import METRIC_KEYS, NO_HUMAN, OK
from tpi_logs.evaluation.command import evaluate
from tpi_logs.evaluation.report import read_cells, summarise
from tpi_logs.evaluation.rows import template_row
from tpi_logs.evaluation.study import run_study
from tpi_logs.metrics import metric_key, path_metrics
from tpi_logs.store import TemplateStore


def study(store: Path, out: Path, **kwargs) -> Path:
    with TemplateStore(store, create=False) as opened:
        ids = [s.id for s in opened.summaries()]
        tasks = cases_of_templates(opened.load_all())
        options = kwargs.pop("options", StudyOptions(fuse=2))
        return run_study(ids, opened.get, tasks, out, options, **kwargs).cells_path


@pytest.fixture(scope="module")
def local(sample: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> list[dict]:
    """The study in this process, one row per chunk."""
    out = tmp_path_factory.mktemp("local")
    return list(read_cells(study(sample["store"], out, workers=1, chunk_rows=1)))


def test_every_pair_has_a_cell_per_method(local: list[dict], demos: tuple) -> None:
    n = len(demos)
    methods = [c["method"] for c in local]
    assert methods.count("tpi") == methods.count("dmp") == n * n
    assert methods.count("fused") == n
    assert {(c["template"], c["task"]) for c in local if c["method"] == "tpi"}.__len__() == n * n


def test_self_mapping_reproduces_the_demonstration(local: list[dict], demos: tuple) -> None:
    own = [c for c in local if c["method"] == "tpi" and c["template"] == c["task"]]
    assert len(own) == len(demos)
    for cell in own:
        assert cell["status"] == OK, cell["problem"]
        for basis in ("time", "arc"):
            for space in ("left", "right"):  # image space, as the paper's Table I
                assert cell[f"r2_{basis}_{space}"] > 0.99, (cell["task"], space, basis)
            # each camera's route snaps to a 1 px lattice, so the triangulated depth is jittery
            assert cell[f"r2_{basis}_3d"] > 0.95, (cell["task"], basis)


def test_waypoint_tasks_report_a_hit(local: list[dict]) -> None:
    exp5 = [c for c in local if c["method"] == "tpi" and c["task_experiment"] == 5]
    others = [c for c in local if c["method"] == "tpi" and c["task_experiment"] != 5]
    assert all(c["waypoint_hit"] is None for c in others)
    assert [c["waypoint_hit"] for c in exp5 if c["status"] == OK]
    assert all(isinstance(c["waypoint_hit"], bool) for c in exp5 if c["status"] == OK)


def test_grouped_tables_are_the_means_of_their_cells(local: list[dict]) -> None:
    summary = summarise(local)
    for method in ("tpi", "dmp"):
        ok = [c for c in local if c["method"] == method and c["status"] == OK]
        for key in METRIC_KEYS:
            for out in (1, 4, 5):
                for inp in (1, 4, 5):
                    want = [
                        c[key]
                        for c in ok
                        if (c["task_experiment"], c["template_experiment"]) == (out, inp)
                        and c.get(key) is not None
                    ]
                    got = summary.matrix[method][key].get((out, inp))
                    if want:
                        assert got == pytest.approx(np.mean(want), rel=1e-12)
                    else:
                        assert got is None
                own = [
                    c[key] for c in ok if c["template"] == c["task"] and c["task_experiment"] == out
                ]
                assert summary.self_mapping[method][key][out] == pytest.approx(np.mean(own))
        r2 = [c["r2_time_left"] for c in ok if c.get("r2_time_left") is not None]
        share = summary.good_share[method]["left"]["time"]
        assert share == pytest.approx(np.mean(np.array(r2) > 0.7))


def test_a_rows_batched_metrics_are_those_of_each_plan_alone(sample: dict[str, Path]) -> None:
    """The row's metrics come from one batched resampling; each equals ``path_metrics`` of that
    cell's own left-camera plan against the task's human path, bit for bit."""
    with TemplateStore(sample["store"], create=False) as opened:
        templates = opened.load_all()
    tasks = cases_of_templates(templates)
    cells, kept = template_row(templates[2], tasks, StudyOptions(baseline=False))
    ok = [(c, t) for c, t in zip(cells, tasks, strict=True) if c["status"] == OK]
    assert len(ok) == len(kept) >= 2
    for (cell, task), (_, _, plan) in zip(ok, kept, strict=True):
        for basis in ("time", "arc"):
            want = path_metrics(plan, task.human["left"], basis=basis)
            for metric in ("apd", "msd", "r2"):
                assert cell[metric_key(metric, basis, "left")] == getattr(want, metric)


@pytest.mark.slow
def test_process_pool_and_dask_cluster_equal_the_local_run(
    sample: dict[str, Path], local: list[dict], tmp_path: Path
) -> None:
    distributed = pytest.importorskip("dask.distributed")
    pooled = study(sample["store"], tmp_path / "pool", workers=2, chunk_rows=2)
    assert list(read_cells(pooled)) == local
    # one Dask worker process: the rows still travel to it (scatter, pickled templates and
    # scenes) and back; two of them cost another ~3.7 s of CPU (a spawned interpreter, its
    # imports and kernels) and test no other code of ours: the out-of-order completion of
    # chunks is run_jobs', which the 2-process pool above runs
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        on_dask = study(
            sample["store"], tmp_path / "dask", scheduler=cluster.scheduler_address, chunk_rows=2
        )
    assert on_dask.read_text() == pooled.read_text()


def test_empty_store_is_a_clear_error(tmp_path: Path) -> None:
    empty = tmp_path / "empty.sqlite"
    TemplateStore(empty).close()
    with pytest.raises(TpiError, match=r"empty\.sqlite: the template store is empty"):
        evaluate(empty, tmp_path / "out")


def test_one_template_gives_its_self_mapping_and_says_so(
    sample: dict[str, Path], tmp_path: Path
) -> None:
    one = tmp_path / "one.sqlite"
    with TemplateStore(sample["store"], create=False) as full, TemplateStore(one) as single:
        single.add(full.load_all()[0])
    # without figures: a one-template study's (a 1 x 1 heatmap, one path) are test_report's
    done = evaluate(one, tmp_path / "out", StudyOptions(fuse=2), workers=1, plots=False)
    assert any("only one template" in w for w in done.warnings)
    cells = list(read_cells(done.study.cells_path))
    tpi = [c for c in cells if c["method"] == "tpi"]
    assert len(tpi) == 1 and tpi[0]["status"] == OK
    assert not [c for c in cells if c["method"] == "fused"]  # no other template to fuse


def test_tasks_without_a_human_path_are_planned_with_metrics_missing(
    sample: dict[str, Path], demos: tuple, tmp_path: Path
) -> None:
    done = evaluate(
        sample["store"],
        tmp_path / "out",
        StudyOptions(baseline=False),
        task_paths=[sample["task"]],
        workers=1,
        plots=False,  # a blind study's figures ("no data" cells, no hull) are test_report's
    )
    assert any("have no human path" in w for w in done.warnings)
    cells = list(read_cells(done.study.cells_path))
    assert len(cells) == len(demos)
    planned = [c for c in cells if c["status"] == NO_HUMAN]
    assert planned, [c["problem"] for c in cells]
    for cell in planned:
        assert cell["ipa_iterations"] is not None  # a plan was made
        assert all(cell.get(k) is None for k in METRIC_KEYS)
    report = (tmp_path / "out" / "report.md").read_text()
    assert f"{len(planned)} no human path" in report.split("## Summary")[1]  # in the summary
    assert "Note**: " in report and "have no human path" in report  # the warning, in the report
    page = (tmp_path / "out" / "report.html").read_text()
    assert "<table>" in page and "have no human path" in page
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["cells"]["tpi"]


def test_linear_dmp_equals_the_dmp_run_for_a_new_start_and_goal() -> None:
    dmp_module = pytest.importorskip("movement_primitives.dmp")
    t = np.linspace(0.0, 3.0, 61)
    path = np.c_[0.1 * np.sin(t), 0.05 * t, 0.6 + 0.02 * t**2]
    linear = LinearDMP.imitate(path, dt=0.05)
    start, goal = path[0] + [0.03, -0.02, 0.01], path[-1] + [-0.05, 0.04, 0.02]
    direct = dmp_module.DMP(
        n_dims=3, execution_time=3.0, dt=0.05, n_weights_per_dim=20, int_dt=0.005
    )
    direct.imitate(t, path)
    direct.configure(start_y=start, goal_y=goal)
    want = direct.open_loop()[1][: len(path)]
    np.testing.assert_allclose(linear(start, goal), want, atol=1e-9)
    assert np.abs(linear(start, goal) - path).max() > 0.01  # the new start and goal did move it
