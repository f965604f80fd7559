"""The fused-vs-single table: per task, the fused cell beside the singles of the same task."""

from __future__ import annotations

import pytest

from tpi_logs.evaluation.document import markdown
from tpi_logs.evaluation.report import FUSION_KEYS, summarise


def _cell(template: str, task: str, method: str, score: float, msd: float, exp_in: int = 1):
    cell = {
        "template": template,
        "template_experiment": exp_in,
        "task": task,
        "task_experiment": 1,
        "method": method,
        "status": "ok",
        "score": score,
    }
    return cell | {key: (msd if key.startswith("msd") else 0.9) for key in FUSION_KEYS}


def test_fused_is_compared_with_the_best_scored_other_template_and_the_same_experiment() -> None:
    cells = [
        _cell("a", "a", "tpi", 0.99, 1.0),  # the task's own demonstration: left out
        _cell("b", "a", "tpi", 0.80, 40.0),  # best-scored other template
        _cell("c", "a", "tpi", 0.50, 20.0),
        _cell("d", "a", "tpi", 0.90, 99.0, exp_in=2),  # scored higher, but another experiment
        _cell("b", "a", "fused", 0.80, 10.0),
    ]
    fusion = summarise(cells).fusion["msd_time_left"]
    assert fusion["fused"] == 10.0
    assert fusion["best_single"] == 99.0  # selection's first choice, whatever its experiment
    assert fusion["same_experiment_single"] == pytest.approx(30.0)  # mean of b and c
    assert fusion["tasks"] == 1


def test_no_fused_cells_no_table() -> None:
    summary = summarise([_cell("b", "a", "tpi", 0.8, 4.0)])
    assert summary.fusion == {}
    assert "Fused vs single" not in markdown(summary)
