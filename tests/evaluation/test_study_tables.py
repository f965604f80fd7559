"""The study's matrix files formatted by its workers, and its cells handed over in file order."""

from __future__ import annotations

from pathlib import Path

from tpi_logs.evaluation.cases import StudyOptions, cases_of_templates
from tpi_logs.evaluation.report import (
    Summariser,
    join_tables,
    read_cells,
    summarise,
    write_tables,
)
from tpi_logs.evaluation.study import _InOrder, run_study
from tpi_logs.store import TemplateStore


def test_worker_formatted_tables_and_streamed_summary_equal_those_read_back(
    sample: dict[str, Path], tmp_path: Path
) -> None:
    summariser, chunks = Summariser(), []

    def sink(cells: list[dict]) -> None:
        chunks.append(cells)
        summariser.add_all(cells)

    with TemplateStore(sample["store"], create=False) as opened:
        ids = [s.id for s in opened.summaries()]
        tasks = cases_of_templates(opened.load_all())
        done = run_study(ids, opened.get, tasks, tmp_path / "study", StudyOptions(fuse=2),
                         workers=1, chunk_rows=2, tables=True, cells=sink)  # fmt: skip
    assert done.tables
    cells = list(read_cells(done.cells_path))
    assert [c for chunk in chunks for c in chunk] == cells  # every chunk, in file order
    assert any(c["method"] == "fused" for c in cells)
    write_tables(done.cells_path, tmp_path / "read_back")
    for name in ("cells.csv", "cells.json"):
        written, read_back = (tmp_path / d / name for d in ("study", "read_back"))
        assert written.read_bytes() == read_back.read_bytes()
    assert summariser.summary().to_json() == summarise(cells).to_json()


def test_chunks_reach_the_sink_in_index_order_whatever_order_they_arrive() -> None:
    seen: list[list[int]] = []
    order = _InOrder(seen.append)
    for index in (2, 0, 3, 1, 4):
        order.add(index, [index])
    assert seen == [[0], [1], [2], [3], [4]]


def test_chunks_without_cells_join_to_the_files_of_no_cells(tmp_path: Path) -> None:
    join_tables([("", ""), ("", "")], tmp_path)
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "cells.jsonl").write_text("")
    write_tables(empty / "cells.jsonl", empty)
    for name in ("cells.csv", "cells.json"):
        assert (tmp_path / name).read_bytes() == (empty / name).read_bytes()
