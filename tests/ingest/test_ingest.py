"""Ingest of real logs in every format into a real SQLite store: accuracy, round trip, reruns."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import SampleLogs
from tests.ingest.conftest import Short
from tpi_logs.evaluation.ground_truth import read_ground_truth as ground_truth
from tpi_logs.ingest.build import NOT_A_DEMONSTRATION, read_log, read_scene, template_of
from tpi_logs.ingest.run import INGESTED, PRESENT, SKIPPED, ingest_log, ingest_paths
from tpi_logs.sample.world import make_demonstration
from tpi_logs.store import TemplateStore
from tpi_logs.template import CAMERAS, MARKERS, Role, Template
from tpi_logs.vision.undistort import undistort_points


@pytest.fixture(scope="module")
def templates(logs: dict[str, Path], sample_logs: SampleLogs) -> dict[str, Template]:
    """The templates of ``logs``; the two MCAP demonstrations' are the session's (read once per
    worker from the same files)."""
    return {
        "mcap": sample_logs.template(1, 1),
        "exp5": sample_logs.template(5, 2),
        **{k: template_of(read_log(logs[k]))[0] for k in ("ros1", "ros2", "exp5_raw")},
    }


@pytest.mark.parametrize("name", ["mcap", "exp5", "exp5_raw"])
def test_marker_paths_match_ground_truth(
    name: str, logs: dict[str, Path], templates: dict[str, Template]
) -> None:
    template, truth = templates[name], ground_truth(logs[name])
    cals = {"left": template.scene.calibration.left, "right": template.scene.calibration.right}
    errors = np.concatenate(
        [
            np.linalg.norm(template.paths[c] - undistort_points(truth[c], cals[c]), axis=-1).ravel()
            for c in CAMERAS
        ]
    )
    errors = errors[np.isfinite(errors)]  # frames where the truth says the marker is occluded
    assert np.median(errors) < 0.5
    error_3d = np.linalg.norm(template.path_3d - truth["3d"], axis=-1)
    assert np.median(error_3d) < 0.005  # m
    hand = MARKERS.index("hand")
    assert np.median(error_3d[:, hand]) < 0.002
    assert np.median(template.reprojection_error) < 0.2


def test_template_holds_scene_start_labels_and_provenance(
    logs: dict[str, Path], templates: dict[str, Template]
) -> None:
    template = templates["exp5"]
    demo = make_demonstration(5, 2)
    assert (template.labels.experiment, template.labels.subject) == (5, 2)
    assert template.marker_names == MARKERS
    assert len(template.stamps) == demo.frames
    np.testing.assert_array_equal(template.stamps, demo.stamps)
    assert template.provenance.source == str(logs["exp5"])
    assert not any("ground_truth" in t for t in template.provenance.topics)
    assert template.provenance.t_start <= template.stamps[0] <= template.stamps[-1]
    assert template.stamps[-1] <= template.provenance.t_end
    # the start is the hand at the first frame; target features lie near where the hand ends
    for c in CAMERAS:
        np.testing.assert_allclose(template.scene.start[c], template.paths[c][0])
        features = template.scene.features[c]
        assert features.descriptors.shape == (len(features), 128)
        assert (features.roles == Role.TARGET).sum() >= 8
        assert (features.roles == Role.BACKGROUND).sum() >= 8
    targets = template.scene.features["left"].with_role(Role.TARGET).points
    end = template.paths["left"][-1, MARKERS.index("hand")]
    assert np.median(np.linalg.norm(targets - end, axis=1)) < 60  # px
    # experiment 5 has a waypoint patch: found in both cameras, under the true waypoint
    assert template.scene.waypoints_3d.shape == (1, 3)
    assert np.linalg.norm(template.scene.waypoints_3d[0] - demo.waypoint[0]) < 0.05
    assert templates["mcap"].scene.waypoints_3d.shape == (0, 3)


def test_every_format_gives_the_same_paths(templates: dict[str, Template]) -> None:
    """The same JPEG frames in MCAP, ROS 1 and ROS 2 bags give identical markers.

    The content hash is over the messages' CDR bytes (ROS 1 messages re-serialised), so all three
    formats give one identity and the store keeps that demonstration once.
    """
    reference = templates["mcap"]
    for name in ("ros1", "ros2"):
        other = templates[name]
        np.testing.assert_array_equal(other.stamps, reference.stamps)
        for c in CAMERAS:
            np.testing.assert_allclose(other.paths[c], reference.paths[c], atol=1e-9)
    hashes = {n: templates[n].provenance.content_hash for n in ("mcap", "ros1", "ros2")}
    assert hashes["mcap"] == hashes["ros2"] == hashes["ros1"]


def test_store_round_trip_and_idempotency(
    logs: dict[str, Path], templates: dict[str, Template], short: Short, tmp_path: Path
) -> None:
    store_path = tmp_path / "templates.sqlite"
    first = ingest_paths([logs["exp5"], short.log], store_path)  # short: any length will do
    assert [o.status for o in first] == [INGESTED, INGESTED]
    ids = {o.path.name: o.id for o in first}
    folder = tmp_path / "again" / "deeper"
    folder.mkdir(parents=True)
    (folder / "copy.mcap").symlink_to(short.log)
    again = ingest_paths([tmp_path / "again"], store_path)  # folders are searched recursively
    assert [(o.status, o.id) for o in again] == [(PRESENT, ids[short.log.name])]
    with TemplateStore(store_path) as store:
        assert len(store) == 2
        stored = store.get(ids[logs["exp5"].name])
    fresh = templates["exp5"]  # template_of(read_log(logs["exp5"])), read once per worker
    assert stored.provenance == fresh.provenance
    assert stored.labels == fresh.labels
    np.testing.assert_array_equal(stored.path_3d, fresh.path_3d)
    for c in CAMERAS:
        np.testing.assert_array_equal(stored.paths[c], fresh.paths[c])
        np.testing.assert_array_equal(stored.scene.features[c].roles, fresh.scene.features[c].roles)
        np.testing.assert_array_equal(
            stored.scene.features[c].descriptors, fresh.scene.features[c].descriptors
        )


@pytest.mark.slow
def test_concurrent_ingests_store_one_template(short: Short, tmp_path: Path) -> None:
    """Two processes ingest one log (the demonstration's first 30 frames: what is shared is the
    store, at any length of the log) into one store: one adds it, the other finds it there."""
    store = tmp_path / "shared.sqlite"
    command = [sys.executable, "-m", "tpi_logs", "ingest", "--store", str(store), str(short.log)]
    runs = [
        subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    results = [(r.wait(timeout=120), *r.communicate()) for r in runs]
    assert [code for code, _, _ in results] == [0, 0], results
    outputs = "".join(out for _, out, _ in results)
    assert outputs.count("1 ingested") == 1 and outputs.count("1 already present") == 1
    with TemplateStore(store) as opened:
        assert len(opened) == 1


def test_a_task_log_gives_a_scene_not_a_template(logs: dict[str, Path], tmp_path: Path) -> None:
    with TemplateStore(tmp_path / "s.sqlite") as store:
        outcome = ingest_log(logs["task"], store)
    assert (outcome.status, outcome.reason) == (SKIPPED, NOT_A_DEMONSTRATION)
    scene, human, labels = read_scene(logs["task"])
    assert human is None and (labels.experiment, labels.subject) == (5, 2)
    truth = ground_truth(logs["task"])
    for c, cal in (("left", scene.calibration.left), ("right", scene.calibration.right)):
        start_truth = undistort_points(truth[c][0], cal)
        hand = MARKERS.index("hand")
        assert np.linalg.norm(scene.start[c][hand] - start_truth[hand]) < 0.5
        assert (scene.features[c].roles == Role.TARGET).sum() >= 8
    assert scene.waypoints_3d.shape == (1, 3)
    # a demonstration read as a scene also gives the human path, for the metrics
    scene, human, _ = read_scene(logs["exp5"])
    assert human is not None and human.path_3d.shape == (make_demonstration(5, 2).frames, 4, 3)


@pytest.mark.slow
@pytest.mark.parametrize(("names", "kernel"), [(("short",), False), (("short", "exp5"), True)])
def test_the_marker_kernel_is_loaded_when_it_repays_its_loading(
    names: tuple[str, ...],
    kernel: bool,
    logs: dict[str, Path],
    short: Short,
    sample_logs: SampleLogs,
    tmp_path: Path,
) -> None:
    """One short log is read by the kernel's numpy twin (numba's import and the kernel's loading
    cost more); a process reading several logs loads the kernel. The templates are the same:
    each log's stored one against the other implementation's once (the twin-read short
    demonstration against its kernel-read template, the kernel-read exp5 against the twin read
    here), the kernel-read short one against that template too. ``short`` is demonstration
    (1, 1)'s first 30 frames: which implementation reads is decided by the number of logs."""
    from tests.commands import tpi_process

    paths = {**logs, "short": short.log}
    kernel_read = {"short": short.template, "exp5": sample_logs.template(5, 2)}  # once per worker
    folder = tmp_path / "logs"
    folder.mkdir()
    for name in names:
        (folder / paths[name].name).write_bytes(paths[name].read_bytes())
    store = tmp_path / "s.sqlite"
    result = tpi_process(
        "ingest", folder, "--store", store, "--jobs", "1", env={"PYTHONPROFILEIMPORTTIME": "1"}
    )
    assert result.returncode == 0, result.stderr
    loaded = {line.rsplit("|", 1)[-1].strip() for line in result.stderr.splitlines()}
    assert ("numba" in loaded) is kernel
    # nor do --jobs' bounds load pydantic (cli/values.py), nor does reading load mcap's writer
    assert not {m for m in loaded if m.split(".")[0] == "pydantic"}
    assert "mcap.writer" not in loaded
    with TemplateStore(store) as opened:
        stored = {t.provenance.source.rsplit("/", 1)[-1]: t for t in opened.load_all()}
    for name in names:
        if kernel and name == "exp5":
            made, _ = template_of(read_log(paths[name], compiled=False))
        else:
            made = kernel_read[name]
        np.testing.assert_array_equal(stored[paths[name].name].paths["left"], made.paths["left"])
