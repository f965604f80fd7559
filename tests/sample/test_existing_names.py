"""``tpi-logs sample`` into a folder that already holds a log of that name, or asked for one log
twice, writes nothing.

It has no ``--force``, yet said "exists (use --force to overwrite)", and only after writing the
logs before that name: a partial set beside the user's file. Every name is now checked first.
"""

from __future__ import annotations

from pathlib import Path

from tests.commands import tpi


def test_sample_onto_an_existing_log_name_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "logs"
    out.mkdir()
    mine = out / "exp1_subj02.mcap"
    mine.write_bytes(b"the user's own recording\n")
    (out / "notes.txt").write_text("notes")
    ran = tpi("sample", out, "--experiments", "1", "--subjects", "2")
    assert ran.returncode == 1
    assert ran.stdout == ""  # no blank line from a progress bar either
    assert ran.stderr.splitlines() == [
        f"error: {mine}: exists; sample never replaces a file (choose another folder)"
    ]
    assert "--force" not in ran.stderr + ran.stdout
    assert sorted(p.name for p in out.iterdir()) == ["exp1_subj02.mcap", "notes.txt"]
    assert mine.read_bytes() == b"the user's own recording\n"


def test_a_format_asked_for_twice_is_one_line_and_writes_nothing(tmp_path: Path) -> None:
    """``--also`` the main format (or one twice) named the same log twice: the first write made
    it, the second then failed beside it. Now refused before any work."""
    out = tmp_path / "logs"
    for also in (["--also", "mcap"], ["--also", "ros1", "--also", "ros1"]):
        ran = tpi("sample", out, "--experiments", "1", "--subjects", "1", *also)
        assert ran.returncode == 1
        assert ran.stderr.splitlines() == [
            f"error: --also {also[-1]}: that log is written in {also[-1]} already"
        ]
        assert not out.exists() or not any(out.iterdir())
