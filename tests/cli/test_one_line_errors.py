"""``evaluate``'s refusals are one line on stderr and nothing on stdout.

Its progress bar lived on stdout and, where stdout was no terminal (a pipe, a CI log), its
closing newline came out before every refusal: an empty line on stdout, then the error. The
commands run in this process (``tests.commands.tpi``), whose stdout and stderr are streams that
are no terminal, as a pipe is; rich's console writes to the ``sys.stdout`` of the moment.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.commands import tpi


@pytest.mark.parametrize(
    ("args", "problem"),
    [
        (("--workers", "0"), "--workers 0: must be between 1 and 1024"),
        ((), "no template store here (ingest a demonstration)"),
    ],
    ids=["bad flag", "missing store"],
)
def test_evaluate_refusals_print_one_line_only(tmp_path: Path, args: tuple, problem: str) -> None:
    store = tmp_path / "none.sqlite"
    ran = tpi("evaluate", "--store", store, "--out", tmp_path / "ev", *args)
    assert ran.returncode == 1
    assert ran.stdout == ""
    (line,) = ran.stderr.splitlines()
    assert line.startswith("error: ") and line.endswith(problem), line
    assert not (tmp_path / "ev").exists() and not store.exists()


def test_ingest_of_a_missing_path_prints_one_line_only(tmp_path: Path) -> None:
    missing = tmp_path / "no_such_folder"
    ran = tpi("ingest", missing, "--store", tmp_path / "s.sqlite")
    assert ran.returncode == 1
    assert ran.stdout == ""
    assert ran.stderr.splitlines() == [f"error: {missing}: no such file or directory"]
