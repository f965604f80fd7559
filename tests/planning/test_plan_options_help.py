"""``plan``'s options as a user reads and uses them: units, defaults, where each one applies.

``--radius`` is the candidate cloud's radius in image pixels; ``--space world`` plans with a
cloud of 4 mm and ignored ``--radius 5`` without a word. It is now refused in one line. The
help said "or" of the spaces, "Warp regularisation lambda", "Also write the N best as
alternatives" (default 1) and "Left camera image topic", leaving a user to guess what each
space does, what lambda 0 means, that --top 1 is only the plan, and that topics are found
without the flags.
"""

from __future__ import annotations

from pathlib import Path

from tests.commands import tpi
from tests.foreign import SAMPLES


def _help(*command: str) -> str:
    ran = tpi(*command, "--help", env={"COLUMNS": "400"})
    assert ran.returncode == 0, ran.stderr
    return " ".join(ran.stdout.split())  # one line, whatever the wrapping


def test_radius_with_world_space_is_refused_in_one_line(tmp_path: Path) -> None:
    out = tmp_path / "plan.mcap"
    ran = tpi(
        "plan", "--task", SAMPLES / "task_exp5_subj02.mcap", "--store", tmp_path / "s.sqlite",
        "--space", "world", "--radius", "5", "--out", out,
    )  # fmt: skip
    assert ran.returncode != 0
    lines = ran.stderr.splitlines()
    assert len(lines) == 1, ran.stderr
    assert "--radius" in lines[0] and "--space world" in lines[0] and "4 mm" in lines[0]
    assert not out.exists()


def test_plan_help_says_what_each_option_does_with_units_and_defaults() -> None:
    text = _help("plan")
    assert "image: plan in each camera's pixels, then triangulate" in text
    assert "world: one 3-D warp in metres" in text
    assert "image space, px" in text and "world uses 4 mm" in text  # --radius
    assert "0: the warp passes through every match" in text  # --lam
    assert "1: the plan only" in text  # --top
    assert "found by name when not given" in text  # --left, --right


def test_the_log_options_help_says_what_auto_markers_choose() -> None:
    for command in ("info", "ingest", "plan", "view"):
        text = _help(command)
        assert "auto: tracker when the log has TrackedMarkers topics and no images" in text
        assert "found by name when not given" in text
