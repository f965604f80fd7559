"""The report's planned share and the R² > 0.7 share with and without fallback plans."""

from __future__ import annotations

from tpi_logs.evaluation.cells import CELL_KEYS, FAILED, OK
from tpi_logs.evaluation.document import markdown
from tpi_logs.evaluation.report import planned_share, summarise, summary_lines
from tpi_logs.metrics import metric_key


def _cell(n: int, status: str, evidence: str | None, r2: float | None) -> dict:
    cell = dict.fromkeys(CELL_KEYS)
    cell.update(template=f"t{n}", task="x", template_experiment=1, task_experiment=1,
                method="tpi", status=status, problem="", evidence=evidence)  # fmt: skip
    cell[metric_key("r2", "time", "left")] = r2
    cell[metric_key("r2", "arc", "left")] = r2
    return cell


def test_fallback_cells_count_as_planned_and_are_left_out_of_the_verified_share():
    cells = [
        _cell(0, OK, "features", 0.95),
        _cell(1, OK, "features", 0.9),
        _cell(2, OK, "layout", 0.5),
        _cell(3, OK, "start", 0.8),
        _cell(4, FAILED, None, None),
    ]
    summary = summarise(cells)
    assert planned_share(summary, "tpi") == 0.8
    assert summary.evidence["tpi"] == {"features": 2, "layout": 1, "start": 1}
    assert summary.good_share["tpi"]["left"]["time"] == 0.75
    assert summary.good_share_verified["tpi"]["left"]["time"] == 1.0
    text = markdown(summary)
    assert "## Planned share and what the plans rest on" in text
    assert (
        "| tpi | 80.0% | 2 features, 1 layout, 1 start | 75.0% | 75.0% | 100.0% | 100.0% |" in text
    )
    assert "  planned 80.0% (2 features, 1 layout, 1 start)" in summary_lines(summary)


def test_cells_without_an_evidence_field_rest_on_features():
    """Cells written before the field existed (or by the baseline) count as feature-based."""
    summary = summarise([_cell(0, OK, None, 0.9)])
    assert summary.evidence["tpi"] == {"features": 1}
