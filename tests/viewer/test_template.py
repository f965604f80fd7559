"""A template logged headlessly and read back with rerun's own reader."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.factories import reach_template
from tests.viewer.viewer_samples import read_rrd
from tpi_logs.errors import TpiError
from tpi_logs.template import MARKERS
from tpi_logs.viewer import blueprint, log_template, save_rrd


def test_template_entities_timeline_and_blueprint(tmp_path: Path) -> None:
    template = reach_template(steps=12)

    def build(rec):  # type: ignore[no-untyped-def]
        log_template(rec, template, rig=True)
        return blueprint(plan_spaces=("template/left", "template/right"), series=True)

    out = save_rrd(tmp_path / "t.rrd", build)
    rec = read_rrd(out)
    for marker in MARKERS:
        for root in ("template/left/path", "template/right/path", "world/template/path"):
            assert rec.entities[f"/{root}/{marker}"].static
    assert rec.entities["/template/left/features"].static
    assert rec.entities["/world/rig/right"].static
    # one row per step on both timelines, the stamps exactly the template's
    assert rec.frames("/template/left/step") == list(range(12))
    assert rec.frames("/world/template/step", "stamp") == template.stamps.tolist()
    assert len(rec.frames("/metrics/reprojection_error/hand")) == 12
    # the blueprint is its own store, with the views we asked for
    assert "/viewport" in rec.blueprint_entities
    assert rec.views == {  # no camera panel: a template alone has no frames to show
        ("2D", "template/left"),
        ("2D", "template/right"),
        ("3D", "world"),
        ("TimeSeries", "metrics"),
        ("TextLog", "log"),
        ("TextDocument", "legend"),
    }
    assert list(tmp_path.iterdir()) == [out]


@pytest.mark.slow
def test_rerun_verifies_the_file(tmp_path: Path) -> None:
    template = reach_template(steps=4)
    out = save_rrd(tmp_path / "t.rrd", lambda rec: (log_template(rec, template), blueprint())[1])
    result = subprocess.run(
        [sys.executable, "-m", "rerun_cli", "rrd", "verify", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr


def test_failed_build_leaves_nothing(tmp_path: Path) -> None:
    def build(rec):  # type: ignore[no-untyped-def]
        log_template(rec, reach_template(steps=3))
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        save_rrd(tmp_path / "t.rrd", build)
    assert list(tmp_path.iterdir()) == []


def test_save_needs_rrd_suffix(tmp_path: Path) -> None:
    with pytest.raises(TpiError, match=r"t\.txt"):
        save_rrd(tmp_path / "t.txt", lambda rec: blueprint())
