"""The command line as a user meets it: the entry point in a fresh process, commands in this one."""

from __future__ import annotations

import pstats
import subprocess
import sys
from pathlib import Path

import pytest

from tests.commands import tpi
from tpi_logs import __version__

pytestmark = pytest.mark.slow  # end-to-end: whole commands


def test_version_prints_the_package_version() -> None:
    result = tpi("--version")
    assert result.returncode == 0
    assert result.stdout.strip() == f"tpi-logs {__version__}"


def test_help_lists_the_program() -> None:
    result = tpi("--help")
    assert result.returncode == 0
    assert "Template path imitation" in result.stdout


def test_the_program_ends_with_the_commands_exit_code_after_the_exit_handlers(
    tmp_path: Path,
) -> None:
    """``program`` (``python -m tpi_logs``, the ``tpi-logs`` script) skips only the interpreter's
    teardown: exit handlers run, buffered output reaches the pipe, and the exit code is the
    command's (0 done, 1 bad input, 2 usage)."""
    code = (
        "import atexit, sys; atexit.register(lambda: print('handler ran'));"
        "sys.stdout.write('buffered '); sys.argv = ['tpi-logs', *sys.argv[1:]];"
        "from tpi_logs.cli import program; program()"
    )
    done = subprocess.run([sys.executable, "-c", code, "--version"], capture_output=True, text=True)
    assert (done.returncode, done.stdout) == (0, f"buffered tpi-logs {__version__}\nhandler ran\n")
    missing = tmp_path / "missing.mcap"
    args = ["plan", "--task", str(missing), "--store", str(tmp_path / "s.sqlite")]
    done = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True)
    assert done.returncode == 1
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("error: ")
    assert done.stdout == "buffered handler ran\n"
    done = subprocess.run([sys.executable, "-c", code, "plan", "--top", "0"], capture_output=True)
    assert done.returncode == 2
    assert list(tmp_path.iterdir()) == []


def test_the_program_waits_for_a_thread_that_is_not_a_daemon(tmp_path: Path) -> None:
    """A thread still running when the command returns (not a daemon) finishes its work: the
    program then ends through the interpreter's teardown, which joins it."""
    done_file = tmp_path / "written"
    code = (
        "import sys, threading, time; sys.argv = ['tpi-logs', '--version'];"
        f"threading.Thread(target=lambda: (time.sleep(0.5), open({str(done_file)!r}, 'w').close()))"
        ".start(); from tpi_logs.cli import program; program()"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done_file.exists()


def test_the_program_under_cprofile_writes_the_profile(tmp_path: Path) -> None:
    """``python -m tpi_logs`` (the package's ``__main__``) under cProfile: the command's output,
    then the profile written after the interpreter's teardown."""
    out = tmp_path / "tpi.prof"
    command = [sys.executable, "-m", "cProfile", "-o", str(out), "-m", "tpi_logs", "--version"]
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"tpi-logs {__version__}" and done.stderr == ""
    assert pstats.Stats(str(out)).total_calls > 0


def test_demo_into_an_unwritable_folder_is_a_one_line_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    result = tpi("demo", "--out", str(blocker / "out"))
    assert result.returncode == 1
    assert result.stderr == f"error: {blocker / 'out'}: cannot write there (Not a directory)\n"
    assert [p.name for p in tmp_path.iterdir()] == ["file"]


def test_the_package_exports_load_on_first_use() -> None:
    """``import tpi_logs`` stays light; every name in ``__all__`` resolves when asked for (the
    planner then loaded, numba still not: its kernels are made on first use)."""
    code = (
        "import sys, tpi_logs; light = 'numba' not in sys.modules and 'cv2' not in sys.modules; "
        "[getattr(tpi_logs, n) for n in tpi_logs.__all__]; "
        "print(light, 'tpi_logs.imitation.plan' in sys.modules and 'numba' not in sys.modules)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["True", "True"]


@pytest.mark.parametrize(
    ("args", "flag"),
    [
        (["evaluate", "--route", "single"], "--route must be one of dp, single-pass; got 'single'"),
        (["plan", "--task", "t.mcap", "--space", "moon"], "--space must be one of image, world"),
        (["plan", "--task", "t.mcap", "--top", "0"], "--top 0: must be between 1 and 100"),
        (["ingest", "x.mcap", "--markers", "eyes"], "--markers must be one of auto, images"),
    ],
)
def test_a_bad_choice_is_refused_before_any_work(
    tmp_path: Path, args: list[str], flag: str
) -> None:
    """The CLI checks every choice up front: one line naming the flag, nothing created."""
    out = tmp_path / "out"
    store = tmp_path / "store.sqlite"
    extra = ["--out", str(out)] if args[0] == "evaluate" else []
    result = tpi(*args, *extra, "--store", store, cwd=tmp_path)
    assert result.returncode == 1
    assert result.stderr.startswith(f"error: {flag}") and result.stderr.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("args", "problem"),
    [
        (("plan", "--task", "x.mcap", "--top", "abc"), "tpi-logs plan: Invalid value for '--top'"),
        (("plan", "--bogus"), "tpi-logs plan: No such option: --bogus"),
        (("nosuch",), "tpi-logs: No such command 'nosuch'"),
    ],
)
def test_a_usage_error_is_one_line_and_exit_2(args: tuple[str, ...], problem: str) -> None:
    result = tpi(*args)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {problem}"), result.stderr
    assert lines[0].endswith("--help')") and result.stdout == ""


def test_no_arguments_prints_the_help() -> None:
    result = tpi()
    assert result.returncode == 0 and "Usage: tpi-logs" in result.stdout
