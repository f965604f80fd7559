"""``tpi-logs info`` and the config file, as a user meets them."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.commands import tpi
from tpi_logs.errors import TpiError
from tpi_logs.ingest.config import config_from_options, load_config


@pytest.mark.slow
def test_info_lists_topics_counts_and_uses(logs: dict[str, Path]) -> None:
    result = tpi("info", logs["ros1"], env={"COLUMNS": "200"})
    assert result.returncode == 0, result.stderr
    rows = {ln.split("│")[1].strip(): ln for ln in result.stdout.splitlines() if ln.count("│") > 3}
    assert "left images (markers and scene)" in rows["/stereo/left/image_raw/compressed"]
    assert "62" in rows["/stereo/left/image_raw/compressed"]
    assert "right calibration" in rows["/stereo/right/camera_info"]
    assert "ignored (ground truth" in rows["/tpi/ground_truth/markers"]
    assert "labels" in rows["/tpi/demo_info"]


def test_config_file_and_command_line_override_discovery(tmp_path: Path) -> None:
    config = tmp_path / "ingest.toml"
    config.write_text(
        '[topics]\nleft = "/a"\nright = "/b"\n[markers]\nmax_gap_frames = 2\n'
        "[markers.colours]\nhand = [200, 30, 200]\n[pairing]\ntolerance_ms = 2.5\n"
    )
    settings = config_from_options(config, None, "/c")
    assert (settings.overrides.left, settings.overrides.right) == ("/a", "/c")
    assert settings.max_gap == 2 and settings.stream.tolerance_ns == 2_500_000
    assert settings.stream.marker_names == ("hand",)
    config.write_text("[topics]\nleft_camera = '/a'\n")
    with pytest.raises(TpiError, match=r"unknown key\(s\) in \[topics\]: left_camera"):
        load_config(config)
