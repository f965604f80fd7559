"""A command whose output is a folder (an evaluation, a ROS 2 bag) never replaces a file.

``--force`` replaces an output of the command's own kind. A folder of another kind was
already refused; a *file* (or a symbolic link) at the output path was deleted and replaced by
the folder: ``tpi-logs evaluate --out results.txt --force`` removed the user's results.txt.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.commands import tpi
from tests.conftest import SampleLogs
from tpi_logs.atomic import atomic_path, new_temp, publish
from tpi_logs.errors import OutputError


def test_a_folder_is_never_published_onto_a_file(tmp_path: Path) -> None:
    mine = tmp_path / "results.txt"
    mine.write_text("mine")
    with (
        pytest.raises(OutputError, match="is a file, not a folder this command writes"),
        atomic_path(mine, overwrite=True, folder=True) as tmp,
    ):
        tmp.mkdir()
    tmp = new_temp(mine, folder=True)  # a caller that did not say it makes a folder
    with pytest.raises(OutputError, match="is a file, not a folder this command writes"):
        publish(tmp, mine, overwrite=True)
    assert mine.read_text() == "mine"


def test_a_file_still_replaces_a_file_with_overwrite(tmp_path: Path) -> None:
    final = tmp_path / "plan.mcap"
    final.write_text("old")
    with atomic_path(final, overwrite=True) as tmp:
        tmp.write_text("new")
    assert final.read_text() == "new"


@pytest.fixture(scope="module")
def store(sample_logs: SampleLogs, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return sample_logs.store(tmp_path_factory.mktemp("store") / "t.sqlite", [(1, 1), (5, 1)])


@pytest.mark.parametrize("kind", ["file", "link"])
def test_evaluate_force_never_replaces_a_users_file(store: Path, tmp_path: Path, kind: str):
    mine = tmp_path / "results.txt"
    mine.write_text("the user's results")
    out = mine if kind == "file" else tmp_path / "results"
    if kind == "link":
        out.symlink_to(mine)
    ran = tpi("evaluate", "--store", store, "--out", out, "--force", "--no-baseline")
    assert ran.returncode == 1
    assert ran.stderr.strip().splitlines() == [
        f"error: {out}: is a {kind}, not a folder this command writes; refusing to replace it "
        "(choose another name)"
    ]
    assert mine.read_text() == "the user's results"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted({mine.name, out.name})
