"""``evaluate --out DIR``: the whole set swapped in with a manifest, its own scratch, and a folder
of the user's refused (issue 10, rows 2 and 9)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.conftest import SampleLogs
from tpi_logs.errors import OutputError
from tpi_logs.evaluation.cases import StudyOptions, cases_of_templates
from tpi_logs.evaluation.command import MANIFEST, evaluate
from tpi_logs.evaluation.study import run_study
from tpi_logs.store import TemplateStore

QUICK = StudyOptions(baseline=False)


@pytest.fixture(scope="module")
def store(sample_logs: SampleLogs, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return sample_logs.store(tmp_path_factory.mktemp("ev") / "s.sqlite", [(1, 1), (5, 1)])


def _user_parts(folder: Path) -> Path:
    (folder / "parts").mkdir(parents=True)
    kept = folder / "parts" / "my-notes.txt"
    kept.write_text("the user's")
    return kept


def test_run_study_keeps_a_parts_folder_it_did_not_create(store: Path, tmp_path: Path) -> None:
    kept = _user_parts(tmp_path)
    with TemplateStore(store, create=False) as opened:
        ids = [s.id for s in opened.summaries()]
        tasks = cases_of_templates(opened.load_all())
        result = run_study(ids, opened.get, tasks, tmp_path, QUICK, workers=1)
    assert kept.read_text() == "the user's"
    assert result.cells == 4
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cells.jsonl", "parts", "plans.npz"]


def test_a_folder_of_the_users_is_refused_even_with_force(store: Path, tmp_path: Path) -> None:
    kept = _user_parts(tmp_path / "out")
    for force in (False, True):
        with pytest.raises(OutputError, match="another kind"):
            evaluate(store, tmp_path / "out", QUICK, workers=1, plots=False, force=force)
    assert kept.read_text() == "the user's"
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["parts"]


def test_the_set_is_swapped_in_whole_with_a_manifest(store: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()  # an empty folder is no one's work: used without --force
    first = evaluate(store, out, QUICK, workers=1, plots=False)
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["complete"] is True
    assert sorted(manifest["files"]) == sorted(p.name for p in out.iterdir() if p.name != MANIFEST)
    assert all(p.parent == out and p.exists() for p in first.files)
    assert first.study.cells_path == out / "cells.jsonl"
    with pytest.raises(OutputError, match="use --force"):
        evaluate(store, out, QUICK, workers=1, plots=False)
    (out / "report.md").write_text("stale")  # a file of the old set: replaced with the rest
    again = evaluate(store, out, QUICK, workers=1, plots=False, force=True)
    assert (out / "report.md").read_text() != "stale"
    assert again.study.cells == first.study.cells
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no temporaries, no old set
