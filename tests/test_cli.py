"""The command line as a user meets it: the installed console script in a subprocess."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tpi_logs import __version__

pytestmark = pytest.mark.slow  # end-to-end: whole commands


def tpi(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "tpi_logs", *args], capture_output=True, text=True, timeout=120
    )


def test_version_prints_the_package_version() -> None:
    result = tpi("--version")
    assert result.returncode == 0
    assert result.stdout.strip() == f"tpi-logs {__version__}"


def test_help_lists_the_program() -> None:
    result = tpi("--help")
    assert result.returncode == 0
    assert "Template path imitation" in result.stdout


def test_demo_into_an_unwritable_folder_is_a_one_line_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    result = tpi("demo", "--out", str(blocker / "out"))
    assert result.returncode == 1
    assert result.stderr == f"error: {blocker / 'out'}: cannot write there (Not a directory)\n"
    assert [p.name for p in tmp_path.iterdir()] == ["file"]


def test_the_package_exports_load_on_first_use() -> None:
    """``import tpi_logs`` stays light; every name in ``__all__`` resolves when asked for."""
    code = (
        "import sys, tpi_logs; light = 'numba' not in sys.modules and 'cv2' not in sys.modules; "
        "[getattr(tpi_logs, n) for n in tpi_logs.__all__]; print(light, 'numba' in sys.modules)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["True", "True"]
