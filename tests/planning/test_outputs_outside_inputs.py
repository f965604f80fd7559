"""Outputs never go inside an input: a ROS 2 bag folder given as the task (or shown by ``view``)
gets no plan, recording or folder written into it.

The bag is written by rosbags' own writer (the committed task scene as a ROS 2 sqlite3 bag,
the sample's topics with raw rgb8 frames). Each refusal is one line naming the output and
the log, before any work, and the bag folder holds exactly what it held.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from tests.commands import tpi
from tests.foreign import SAMPLES, STEREO, build, sample_records


@pytest.fixture(scope="module")
def task_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    source = sample_records(SAMPLES / "task_exp1_subj01.mcap")
    source.records = source.records[:12]  # a few stereo pairs: nothing is read before the refusal
    return build(tmp_path_factory.mktemp("bag") / "task_ros2", source, STEREO, "ros2")


@pytest.fixture(scope="module")
def full_task_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    source = sample_records(SAMPLES / "task_exp1_subj01.mcap")
    return build(tmp_path_factory.mktemp("bag") / "task_ros2", source, STEREO, "ros2")


def _tree(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        if p.is_file()
        else ""
        for p in sorted(folder.rglob("*"))
    }


INSIDE = {  # command, the output inside the bag, how the log is named, the flag to change
    "plan --out": ("plan", "plan.mcap", "the task log", "--out"),
    "plan --out sub/": ("plan", "sub/plan", "the task log", "--out"),
    "plan --out .planned": ("plan", "task_ros2.planned", "the task log", "--out"),
    "plan --save-rrd": ("plan", "plan.rrd", "the task log", "--save-rrd"),
    "view --save": ("view", "review.rrd", "the log", "--save"),
    "ingest --store": ("ingest", "templates.sqlite", "the log", "--store"),
}


@pytest.mark.parametrize("case", sorted(INSIDE))
def test_an_output_inside_the_bag_given_as_input_is_refused(task_bag, tmp_path, case) -> None:
    command, name, what, flag = INSIDE[case]
    before = _tree(task_bag)
    out = task_bag / name
    store = ("--store", tmp_path / "none.sqlite")
    args = {
        "plan": ("plan", "--task", task_bag, *store),
        "view": ("view", task_bag),
        "ingest": ("ingest", task_bag),
    }[command]
    if flag == "--save-rrd":
        args = (*args, "--out", tmp_path / "out")
    ran = tpi(*args, flag, out)
    assert ran.returncode == 1
    problem = f"is inside {what} {task_bag} (a ROS 2 bag folder); choose another {flag}"
    assert ran.stderr.splitlines() == [f"error: {out}: {problem}"]
    assert _tree(task_bag) == before


def test_plan_out_inside_the_task_bag_through_a_link_is_refused(
    task_bag: Path, tmp_path: Path
) -> None:
    before = _tree(task_bag)
    link = tmp_path / "link"
    link.symlink_to(task_bag)
    ran = tpi("plan", "--task", task_bag, "--out", link / "plan", "--store", tmp_path / "s")
    assert ran.returncode == 1
    assert len(ran.stderr.strip().splitlines()) == 1
    assert "is inside the task log" in ran.stderr and "Traceback" not in ran.stderr
    assert _tree(task_bag) == before


def test_a_plan_of_a_bag_task_goes_beside_it_never_into_it(
    full_task_bag: Path, store: Path
) -> None:
    before = _tree(full_task_bag)
    inside = full_task_bag / "plan.mcap"
    ran = tpi("plan", "--task", full_task_bag, "--out", inside, "--store", store)
    assert ran.returncode == 1, ran.stdout
    assert "is inside the task log" in ran.stderr
    assert _tree(full_task_bag) == before
    ran = tpi("plan", "--task", full_task_bag, "--store", store)  # the default: beside it
    assert ran.returncode == 0, ran.stderr
    assert (full_task_bag.parent / "task_ros2.planned" / "metadata.yaml").is_file()
    assert _tree(full_task_bag) == before


@pytest.mark.parametrize("kind", ["file", "link"])
def test_a_bag_plan_never_replaces_a_users_file_or_link_even_with_force(
    task_bag: Path, tmp_path: Path, kind: str
) -> None:
    mine = tmp_path / "notes.txt"
    mine.write_text("the user's notes")
    out = mine if kind == "file" else tmp_path / "link"
    if kind == "link":
        out.symlink_to(mine)
    ran = tpi("plan", "--task", task_bag, "--out", out, "--force", "--store", tmp_path / "s")
    assert ran.returncode == 1
    assert ran.stderr.strip() == (
        f"error: {out}: is a {kind}, not a folder this command writes; refusing to replace it "
        "(choose another name)"
    )
    assert mine.read_text() == "the user's notes"
    assert out.is_symlink() == (kind == "link")
