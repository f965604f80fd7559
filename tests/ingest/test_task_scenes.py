"""Task logs beside demonstrations: skipped by ingest; as scenes they need only the hand's start.

Also the console: one summary line of warnings per file, every warning with ``-v``.
"""

from __future__ import annotations

import io
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rich.console import Console

from tests.commands import tpi
from tests.conftest import SampleLogs
from tests.ingest.conftest import rewrite
from tpi_logs.evaluation.ground_truth import read_ground_truth as ground_truth
from tpi_logs.imitation.correspond import start_pairs
from tpi_logs.ingest.build import NOT_A_DEMONSTRATION, SceneWarning, read_scene
from tpi_logs.ingest.console import print_outcomes
from tpi_logs.ingest.run import FAILED, INGESTED, SKIPPED, ingest_log, ingest_paths
from tpi_logs.store import TemplateStore
from tpi_logs.template import MARKERS
from tpi_logs.vision.undistort import undistort_points

ELBOW, HAND = MARKERS.index("elbow"), MARKERS.index("hand")


@pytest.fixture(scope="module")
def hidden_elbow(sample_logs: SampleLogs) -> Path:
    """Experiment 2, subject 10 at rest: the left camera never sees the elbow (as in the 75-set)."""
    return sample_logs.log(2, 10, task=True)


@pytest.fixture(scope="module")
def exp3(sample_logs: SampleLogs) -> Path:
    """Experiment 3: the shoulder is hidden for more than 5 frames (long gaps, warnings)."""
    return sample_logs.log(3, 1)


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return tpi(*args, env={"COLUMNS": "200"})


@pytest.mark.slow
def test_ingest_skips_task_logs_beside_demonstrations(
    logs: dict[str, Path], hidden_elbow: Path, tmp_path: Path
) -> None:
    folder = tmp_path / "sample_logs"
    folder.mkdir()
    for log in (logs["exp5"], logs["task"]):
        shutil.copy(log, folder)
    store = tmp_path / "s.sqlite"
    result = _run("ingest", "--store", str(store), str(folder))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "1 ingested, 1 skipped" in result.stdout
    [line] = [ln for ln in result.stdout.splitlines() if ln.startswith("skipped:")]
    assert NOT_A_DEMONSTRATION in line
    assert "failed" not in result.stdout and "Traceback" not in result.stderr
    with TemplateStore(store) as opened:
        assert len(opened) == 1
    # the kind comes from DemoInfo alone: no frame is read, even of a log whose elbow is hidden
    calls: list[int] = []
    with TemplateStore(store) as opened:
        outcome = ingest_log(hidden_elbow, opened, progress=lambda done, total: calls.append(done))
    assert (outcome.status, outcome.reason, calls) == (SKIPPED, NOT_A_DEMONSTRATION, [])
    assert (outcome.labels.experiment, outcome.labels.subject) == (2, 10)


def test_a_task_scene_needs_only_the_hand(hidden_elbow: Path) -> None:
    truth = ground_truth(hidden_elbow)
    assert np.isnan(truth["left"][:, ELBOW]).all()  # the premise: hidden at rest, all along
    with pytest.warns(SceneWarning, match="elbow never found by the left camera"):
        scene, human, labels = read_scene(hidden_elbow)
    assert human is None and (labels.experiment, labels.subject) == (2, 10)
    assert np.isnan(scene.start["left"][ELBOW]).all()
    assert np.isnan(scene.start_3d[ELBOW]).all()
    cal = {"left": scene.calibration.left, "right": scene.calibration.right}
    for camera in ("left", "right"):
        start = scene.start[camera]
        hand = undistort_points(truth[camera][0], cal[camera])[HAND]
        assert np.linalg.norm(start[HAND] - hand) < 0.5
        assert np.isfinite(start[MARKERS.index("shoulder")]).all()  # the anchor is still there
    # correspondence skips the NaN anchor: hand and shoulder start pairs only
    for camera in ("left", "world"):
        a, b = start_pairs(scene, scene, camera, anchors=("shoulder", "elbow"))
        assert len(a) == 2 and np.isfinite(a).all() and np.isfinite(b).all()


def _as_demonstration(topic: str, msgtype: str, msg: Any) -> list[tuple[str, str, Any]]:
    if msgtype == "tpi_msgs/msg/DemoInfo":
        msg.kind = "demonstration"
    return [(topic, msgtype, msg)]


def test_a_demonstration_without_a_marker_still_fails_naming_it(
    hidden_elbow: Path, tmp_path: Path
) -> None:
    log = rewrite(hidden_elbow, tmp_path / "exp2_subj10.mcap", "mcap", _as_demonstration)
    [outcome] = ingest_paths([log], tmp_path / "s.sqlite")
    assert outcome.status == FAILED
    assert outcome.reason == "marker never found: elbow (by the left camera)"


@pytest.mark.slow
def test_warnings_are_one_line_per_file_and_all_with_verbose(exp3: Path, tmp_path: Path) -> None:
    [outcome] = ingest_paths([exp3], tmp_path / "s.sqlite")
    assert outcome.status == INGESTED
    gaps = [str(w) for w in outcome.warnings if "shoulder not found" in str(w)]
    assert len(gaps) >= 2 and len(outcome.warnings) > len(gaps)  # and the epipolar drops
    out = io.StringIO()
    print_outcomes([outcome], Console(file=out, width=200))
    [line] = [ln for ln in out.getvalue().splitlines() if ln.startswith("warning:")]
    assert f"{len(gaps)} marker gaps longer than 5 frames bridged" in line
    assert "marker detections off the epipolar line dropped" in line and str(exp3) in line
    result = _run("ingest", "-v", "--store", str(tmp_path / "s.sqlite"), str(exp3))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "1 already present" in result.stdout
    shown = [ln for ln in result.stdout.splitlines() if ln.startswith("warning:")]
    assert shown == [f"warning: {exp3}: {w}" for w in outcome.warnings]
