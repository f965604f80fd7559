"""``plan --out`` never writes one format under another's name.

The plan is written in the task's own format (every message copied byte for byte), so an
``--out`` whose suffix names another format would hold, say, MCAP bytes in a ``.bag`` file,
which rosbag, ``ros2 bag``, Foxglove and rerun open by its name and call broken. Such a name
is refused in one line before any work; the task logs are written by mcap's and rosbags' own
writers (the sample's topics, raw rgb8 frames).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.commands import tpi, tpi_process
from tests.foreign import SAMPLES, STEREO, build, sample_records

CASES = [
    ("mcap", "plan.bag", "names a ROS 1 bag, but the plan is written as an MCAP file"),
    ("mcap", "plan.db3", "names a ROS 2 bag's database, but the plan is written as an MCAP file"),
    ("ros1", "plan.mcap", "names an MCAP file, but the plan is written as a ROS 1 bag"),
    ("ros2", "plan.mcap", "names an MCAP file, but the plan is written as a ROS 2 bag folder"),
    ("ros2-mcap", "plan.bag", "names a ROS 1 bag, but the plan is written as a ROS 2 bag folder"),
]


@pytest.fixture(scope="module")
def tasks(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    source = sample_records(SAMPLES / "task_exp1_subj01.mcap")
    source.records = source.records[:12]  # nothing is read before the refusal
    folder = tmp_path_factory.mktemp("tasks")
    names = {"mcap": "task.mcap", "ros1": "task.bag", "ros2": "task_ros2", "ros2-mcap": "task_m"}
    return {fmt: build(folder / name, source, STEREO, fmt) for fmt, name in names.items()}


@pytest.mark.parametrize(("fmt", "name", "problem"), CASES, ids=[f"{c[0]}-{c[1]}" for c in CASES])
def test_an_out_named_for_another_format_is_refused(tasks, tmp_path, fmt, name, problem):
    out = tmp_path / name
    ran = tpi("plan", "--task", tasks[fmt], "--out", out, "--store", tmp_path / "none.sqlite")
    assert ran.returncode == 1
    (line,) = ran.stderr.strip().splitlines()
    assert line.startswith(f"error: {out}: {problem}, like the task"), line
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_the_refusal_is_one_line_from_the_program(tasks, tmp_path):
    out = tmp_path / "plan.bag"
    ran = tpi_process("plan", "--task", tasks["mcap"], "--out", out, "--store", tmp_path / "s")
    assert ran.returncode == 1
    assert ran.stderr.strip() == (
        f"error: {out}: names a ROS 1 bag, but the plan is written as an MCAP file, "
        "like the task (name it .mcap)"
    )
    assert not out.exists()


def test_a_plan_of_a_bag_task_named_bag_is_written(tasks, store, tmp_path):
    """The right suffix (any case) is still written; the store holds the task's experiment."""
    source = sample_records(SAMPLES / "task_exp1_subj01.mcap")
    task = build(tmp_path / "task.bag", source, STEREO, "ros1")
    ran = tpi("plan", "--task", task, "--out", tmp_path / "plan.BAG", "--store", store)
    assert ran.returncode == 0, ran.stderr
    assert (tmp_path / "plan.BAG").read_bytes().startswith(b"#ROSBAG V2.0")
