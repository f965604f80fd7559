"""``tpi-logs templates list|show|rm`` in a subprocess, on a real store file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.commands import tpi
from tests.factories import random_template
from tpi_logs.store import TemplateStore

pytestmark = pytest.mark.slow  # end-to-end: whole commands


def _refuse(constant: str) -> None:
    raise ValueError(f"not strict JSON: {constant}")


@pytest.fixture
def store(tmp_path: Path) -> tuple[Path, list[str]]:
    path = tmp_path / "templates.sqlite"
    with TemplateStore(path) as opened:
        ids = [
            opened.add(random_template(seed, experiment=experiment, subject=seed)).id
            for seed, experiment in ((1, 1), (2, 1), (3, 4))
        ]
    return path, ids


def test_list_json_holds_every_template_and_filters_by_experiment(
    store: tuple[Path, list[str]],
) -> None:
    path, ids = store
    result = tpi("templates", "list", "--store", str(path), "--json")
    assert result.returncode == 0, result.stderr
    rows = json.loads(result.stdout)
    assert sorted(r["id"] for r in rows) == sorted(ids)
    assert {r["experiment"] for r in rows} == {1, 4}
    result = tpi("templates", "list", "--store", str(path), "--experiment", "4", "--json")
    assert [r["id"] for r in json.loads(result.stdout)] == [ids[2]]


def test_list_table_uses_the_store_of_the_environment(store: tuple[Path, list[str]]) -> None:
    path, ids = store
    result = tpi("templates", "list", env={"TPI_LOGS_STORE": str(path)})
    assert result.returncode == 0, result.stderr
    for template_id in ids:
        assert template_id in result.stdout
    assert f"3 template(s) in {path}" in result.stdout


def test_show_reports_provenance_and_feature_counts_by_role(
    store: tuple[Path, list[str]],
) -> None:
    path, ids = store
    template = random_template(2)
    result = tpi("templates", "show", ids[1][:6], "--store", str(path), "--json")
    assert result.returncode == 0, result.stderr
    details = json.loads(result.stdout, parse_constant=_refuse)  # strict JSON, no NaN
    assert details["id"] == ids[1]
    assert details["provenance"]["content_hash"] == template.provenance.content_hash
    assert details["path"]["steps"] == len(template.stamps)
    duration = details["path"]["duration_s"]
    assert duration == pytest.approx(template.duration) and duration == round(duration, 6)
    for camera, features in template.scene.features.items():
        assert sum(details["features"][camera].values()) == len(features)
        assert details["features"][camera]["target"] == int((features.roles == 0).sum())
    assert details["calibration"]["baseline_m"] == pytest.approx(0.12)
    assert details["path"]["reprojection_error_px"]["untracked"] == 1
    text = tpi("templates", "show", ids[1], "--store", str(path))
    assert text.returncode == 0 and f"source: {template.provenance.source}" in text.stdout


def test_rm_removes_one_template_and_unknown_ids_are_one_line_errors(
    store: tuple[Path, list[str]],
) -> None:
    path, ids = store
    result = tpi("templates", "rm", ids[0], "--store", str(path))
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"removed {ids[0]} (experiment 1, subject 1")
    with TemplateStore(path) as opened:
        assert sorted(s.id for s in opened.summaries()) == sorted(ids[1:])
    again = tpi("templates", "rm", ids[0], "--store", str(path))
    assert again.returncode == 1
    assert again.stderr == f"error: {path}: no template with id {ids[0]!r}\n"


def test_a_missing_store_is_an_error_and_is_not_created(tmp_path: Path) -> None:
    missing = tmp_path / "none.sqlite"
    result = tpi("templates", "list", "--store", str(missing))
    assert result.returncode == 1
    assert result.stderr.startswith(f"error: {missing}: no template store here")
    assert not missing.exists()
