"""Outputs never destroy what the command did not write (issue 10, data-loss rows 1-5, 13).

Real files and folders throughout: logs by the project's LogWriter and the sample recorder,
recordings by rerun, stores by SQLite. Each test names the row it guards.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.commands import tpi
from tests.conftest import SampleLogs
from tests.factories import random_template
from tests.viewer.viewer_samples import read_rrd
from tpi_logs.atomic import atomic_path, clean_leftovers
from tpi_logs.errors import OutputError, StoreError, TpiError
from tpi_logs.logs.read import LogReader
from tpi_logs.logs.write import LogFormat, LogWriter, is_bag_folder
from tpi_logs.pipeline import MANIFEST, check_demo_folder, run_demo
from tpi_logs.planning import run_plan
from tpi_logs.store import TemplateStore
from tpi_logs.viewer import save_rrd
from tpi_logs.viewer.layout import blueprint


def _user_folder(path: Path) -> Path:
    path.mkdir(parents=True)
    (path / "notes.txt").write_text("the user's work")
    return path


def _intact(folder: Path) -> bool:
    return (folder / "notes.txt").read_text() == "the user's work"


def _build(rec):  # a tiny real recording
    import rerun as rr

    rec.log("points", rr.Points2D([[1.0, 2.0]]))
    return blueprint()


def one_line_error(result: subprocess.CompletedProcess[str], *needles: str) -> None:
    assert result.returncode != 0, result.stdout
    assert "Traceback" not in result.stderr, result.stderr
    assert result.stderr.strip().count("\n") == 0, result.stderr
    for needle in needles:
        assert needle in result.stderr, result.stderr


# -- row 1: a folder named as the output is refused, --force or not ------------------------------


@pytest.mark.parametrize("overwrite", [False, True])
def test_rrd_onto_a_folder_is_refused_and_the_folder_kept(tmp_path: Path, overwrite: bool) -> None:
    folder = _user_folder(tmp_path / "x.rrd")
    with pytest.raises(OutputError, match="folder"):
        save_rrd(folder, _build, overwrite=overwrite)
    assert _intact(folder)


def test_rrd_replaces_an_existing_file_only_with_overwrite(tmp_path: Path) -> None:
    out = save_rrd(tmp_path / "v.rrd", _build)
    before = out.read_bytes()
    with pytest.raises(OutputError, match="exists"):
        save_rrd(out, _build)
    assert out.read_bytes() == before
    save_rrd(out, _build, overwrite=True)
    assert "/points" in read_rrd(out).entities


def test_plan_out_folder_holding_the_task_is_refused_with_force(
    sample_logs: SampleLogs, tmp_path: Path
) -> None:
    store = sample_logs.store(tmp_path / "store.sqlite", [(1, 1)])
    folder = _user_folder(tmp_path / "work")
    task = folder / "task.mcap"
    task.write_bytes(sample_logs.log(1, 2, task=True).read_bytes())
    with pytest.raises(OutputError, match="holds the task log"):
        run_plan(task, store, out_path=folder, force=True)
    other = _user_folder(tmp_path / "other")
    with pytest.raises(OutputError, match="folder of another kind"):
        run_plan(task, store, out_path=other, force=True)
    assert _intact(folder) and _intact(other) and task.stat().st_size > 0


def _bag(path: Path, stamp: int, *, overwrite: bool = False) -> Path:
    from tpi_logs.logs.schemas import typestore

    with LogWriter(path, LogFormat.ROS2, overwrite=overwrite) as writer:
        msg = typestore().types["std_msgs/msg/String"](data=f"run {stamp}")
        writer.write("/note", "std_msgs/msg/String", msg, stamp)
    return path


def test_a_bag_folder_it_wrote_is_replaced_with_force_and_nothing_else(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "out_ros2", 1)
    assert is_bag_folder(bag)
    with pytest.raises(OutputError, match="exists"):
        _bag(bag, 2)
    _bag(bag, 3, overwrite=True)
    with LogReader(bag) as reader:
        assert [m.stamp_ns for m in reader.messages()] == [3]
    (bag / "calibration.yaml").write_text("the user's file")  # no longer only a bag
    assert not is_bag_folder(bag)
    with pytest.raises(OutputError, match="another kind"):
        _bag(bag, 4, overwrite=True)
    assert (bag / "calibration.yaml").read_text() == "the user's file"


# -- row 4: exclusive creation, no check-then-rename race -----------------------------------------


def test_two_writers_of_one_new_name_one_wins_the_other_is_refused(tmp_path: Path) -> None:
    final = tmp_path / "same.mcap"
    first, second = atomic_path(final), atomic_path(final)
    tmp_a, tmp_b = first.__enter__(), second.__enter__()  # both checked: the name was free
    tmp_a.write_text("plan A")
    tmp_b.write_text("plan B")
    first.__exit__(None, None, None)
    with pytest.raises(OutputError, match="another process"):
        second.__exit__(None, None, None)
    assert final.read_text() == "plan A"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["same.mcap"]  # no temporaries


# -- row 3: demo ---------------------------------------------------------------------------------


def test_demo_refuses_a_non_empty_folder_and_a_store_it_did_not_write(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    with TemplateStore(out / "templates.sqlite") as store:  # the user's own store
        store.add(random_template(1))
    with pytest.raises(OutputError, match="not empty"):
        run_demo(out, tmp_path / "no-logs")
    with pytest.raises(OutputError, match="not written by a demo"):
        run_demo(out, tmp_path / "no-logs", force=True)
    with TemplateStore(out / "templates.sqlite", create=False) as store:
        assert len(store) == 1
    assert sorted(p.name for p in out.iterdir()) == ["templates.sqlite"]
    # a folder a demo wrote (its manifest names the store) may be replaced with force
    (out / MANIFEST).write_text('{"outputs": ["templates.sqlite"]}')
    check_demo_folder(out, ["templates.sqlite"], force=True)


# -- row 5: templates rm --------------------------------------------------------------------------


@pytest.fixture
def three(tmp_path: Path) -> tuple[Path, list[str]]:
    path = tmp_path / "templates.sqlite"
    with TemplateStore(path) as store:
        ids = [store.add(random_template(seed)).id for seed in (1, 2, 3)]
    return path, ids


def test_rm_refuses_short_prefixes_and_keeps_everything(three: tuple[Path, list[str]]) -> None:
    path, ids = three
    with TemplateStore(path) as store:
        with pytest.raises(StoreError, match="too short"):
            store.remove(ids[0][:1])
        with pytest.raises(StoreError, match="too short"):
            store.remove(ids[0][:5])
        assert store.remove(ids[0][:6]).id == ids[0]
        assert len(store) == 2


def test_rm_of_several_needs_yes_without_a_terminal(three: tuple[Path, list[str]]) -> None:
    path, ids = three
    cwd = path.parent
    one_line_error(tpi("templates", "rm", "0", "--store", str(path), cwd=cwd), "too short")
    result = tpi("templates", "rm", ids[0], ids[1], "--store", str(path), cwd=cwd, stdin="y\n")
    one_line_error(result, "--yes")
    one_line_error(tpi("templates", "rm", "--all", "--store", str(path), cwd=cwd), "--yes")
    with TemplateStore(path) as store:
        assert len(store) == 3
    result = tpi("templates", "rm", ids[0], ids[1], "--yes", "--store", str(path), cwd=cwd)
    assert result.returncode == 0, result.stderr
    assert result.stdout.count("removed ") == 2
    with TemplateStore(path) as store:
        assert [s.id for s in store.summaries()] == [ids[2]]


# -- row 13: leftovers of killed runs -------------------------------------------------------------


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_leftovers_of_dead_runs_are_removed_and_nothing_else(tmp_path: Path) -> None:
    dead = _dead_pid()
    ours_dir = tmp_path / f".x.mcap.tpi-tmp-{dead}-0123abcd"
    ours_dir.mkdir()
    (ours_dir / "x.mcap").write_bytes(b"partial")
    ours_file = tmp_path / f".templates.sqlite.tpi-tmp-{dead}-89abcdef"
    ours_file.write_bytes(b"partial store")
    alive = tmp_path / f".y.mcap.tpi-tmp-{os.getppid()}-0123abcd"  # a live process's
    alive.mkdir()
    users = [tmp_path / ".x.mcap.backup", tmp_path / f".x.mcap.tpi-tmp-{dead}-notours"]
    for path in users:
        path.write_text("the user's")
    with atomic_path(tmp_path / "z.rrd") as tmp:
        tmp.write_bytes(b"new")
    assert not ours_dir.exists() and not ours_file.exists()
    assert alive.exists() and all(p.exists() for p in users)
    assert clean_leftovers(tmp_path) == []


def test_a_new_store_cleans_the_temporaries_of_a_killed_creation(tmp_path: Path) -> None:
    leftover = tmp_path / f".templates.sqlite.tpi-tmp-{_dead_pid()}-0badf00d"
    leftover.write_bytes(b"half a store")
    sidecars = [leftover.with_name(leftover.name + s) for s in ("-wal", "-shm", "-journal")]
    for sidecar in sidecars:  # SQLite's files beside the half-made store (killed in WAL mode)
        sidecar.write_bytes(b"log")
    users = [tmp_path / "templates.sqlite-wal.bak", tmp_path / f"{leftover.name}-walrus"]
    for path in users:
        path.write_text("the user's")
    with TemplateStore(tmp_path / "templates.sqlite") as store:
        assert len(store) == 0
    assert not leftover.exists() and not any(s.exists() for s in sidecars)
    assert all(p.exists() for p in users)


# -- rows 15-16: one line for unwritable outputs and bad config values ----------------------------


def test_unwritable_store_location_is_one_line(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(StoreError, match="cannot create the store"):
        TemplateStore(blocker / "templates.sqlite")
    result = tpi("ingest", str(tmp_path), "--store", str(blocker / "s.sqlite"), cwd=tmp_path)
    assert "Traceback" not in result.stderr and result.returncode != 0


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[pairing]\ntolerance_ms = nan", "pairing.tolerance_ms = nan"),
        ("[pairing]\ntolerance_ms = inf", "pairing.tolerance_ms = inf"),
        ("[pairing]\ntolerance_ms = true", "must be a number, not a boolean"),
        ("[pairing]\ntolerance_ms = -2", "finite number in (0,"),
        ("topics = 5", "[topics] must be a table, not an integer"),
        ("[topics]\nleft = 5", "topics.left must be a topic name"),
        ("[markers]\ncolours = [1, 2]", "[markers.colours] must be a table, not an array"),
        ("[markers.colours]\nhand = [true, 0, 0]", "markers.colours.hand must be [r, g, b]"),
        ("[markers]\nmax_gap_frames = true", "must be an integer, not a boolean"),
        ("[markers]\nmax_gap_frames = 1e9", "must be an integer, not a number"),
        ("[markers]\nsource = 3", "markers.source must be one of"),
    ],
)
def test_config_values_are_type_and_range_checked(tmp_path: Path, text: str, needle: str) -> None:
    from tpi_logs.ingest.config import load_config

    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(TpiError) as caught:
        load_config(path)
    assert str(path) in str(caught.value) and needle in str(caught.value)


def test_camera_info_nan_is_named_nan_and_absurd_focal_lengths_refused() -> None:
    import numpy as np

    from tpi_logs.errors import LogError
    from tpi_logs.logs.decode import calibration
    from tpi_logs.logs.schemas import typestore

    types = typestore().types

    def info(fx: float) -> object:
        header = types["std_msgs/msg/Header"](
            stamp=types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="cam"
        )
        k = np.array([fx, 0, 320, 0, fx, 240, 0, 0, 1], dtype=np.float64)
        p = np.array([fx, 0, 320, 0, 0, fx, 240, 0, 0, 0, 1, 0], dtype=np.float64)
        roi = types["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        )
        return types["sensor_msgs/msg/CameraInfo"](
            header=header, height=480, width=640, distortion_model="plumb_bob",
            d=np.zeros(5), k=k, r=np.eye(3).ravel(), p=p, binning_x=0, binning_y=0, roi=roi,
        )  # fmt: skip

    assert calibration(info(500.0), "cam").P[0, 0] == 500.0
    with pytest.raises(LogError, match="NaN"):
        calibration(info(float("nan")), "cam")
    with pytest.raises(LogError, match="implausible"):
        calibration(info(1e300), "cam")
