"""What ``plan`` tells: the templates table, fusion as information, waypoints, metrics with units,
``--json``; and ``info`` on the planned log it wrote. Real commands in subprocesses."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from tests.commands import tpi

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def fused(samples: dict[str, Path], store: Path, tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    """A demonstration planned with --fuse 2 --top 2 --json: the JSON and the output log."""
    out = tmp_path_factory.mktemp("fused") / "planned.mcap"
    result = tpi("plan", "--task", samples["exp5_subj02"], "--store", store, "--fuse", 2,
                 "--top", 2, "--out", out, "--json")  # fmt: skip
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout), out


def test_plan_json_names_sources_weights_waypoints_and_metric_units(fused) -> None:  # type: ignore[no-untyped-def]
    facts, out = fused
    assert facts["output"] == str(out) and facts["task_experiment"] == 5
    first, second = facts["templates"]
    assert (first["experiment"], first["subject"]) == (5, 1)  # each row its own labels
    assert (second["experiment"], second["subject"]) == (1, 1)
    assert facts["fusion"]["sources"] == [first["id"], second["id"]]
    assert sum(facts["fusion"]["weights"]) == pytest.approx(1.0)
    assert first["role"].startswith("fused, weight ")
    assert not any("fused 2 templates" in w for w in facts["warnings"])  # information, not warning
    assert facts["notes"]
    assert {w["plan"] for w in facts["waypoints"]} == {"left", "right"}  # experiment 5: one each
    units = {(m["metric"], m["space"]): m["unit"] for m in facts["metrics"]}
    assert units[("apd", "left")] == "px" and units[("msd", "3d")] == "mm²"
    assert units[("r2", "right")] == ""


def test_plan_table_and_info_on_the_planned_log(
    samples: dict[str, Path],
    store: Path,
    fused,
    tmp_path: Path,  # type: ignore[no-untyped-def]
) -> None:
    result = tpi("plan", "--task", samples["exp5_subj02"], "--store", store, "--top", 2,
                 "--out", tmp_path / "p.mcap")  # fmt: skip
    assert result.returncode == 0, result.stderr
    text = result.stdout
    assert "2 templates scored, 2 usable" in text
    assert re.search(r"rank\s+template\s+exp\s+subj\s+trial\s+score\s+verified\s+used as", text)
    assert re.search(r"\n  1\s+\w{12}\s+5\s+1\s+1\s+0\.\d{3}\s+\d+\s+plan\n", text), text
    assert re.search(r"\n  2\s+\w{12}\s+1\s+1\s+1\s+0\.\d{3}\s+\d+\s+alternative 2\n", text)
    assert re.search(r"waypoints: 0 (met|MISSED)", text)
    assert re.search(r"APD\s+time\s+\d+\.\d\d px\s+\d+\.\d\d px\s+\d+\.\d\d mm", text), text
    assert re.search(r"MSD\s+time\s+\d+\.\d px²", text) and "e+" not in text
    # info on the fused plan's log: the plan summarised, not a list of ignored topics
    _, out = fused
    info = tpi("info", out)
    assert info.returncode == 0, info.stderr
    assert "planned by tpi-logs: 2 plans" in info.stdout
    assert re.search(r"plan: template \w{12}\+\w{12}, image space", info.stdout)
    assert "fusion: left: fused 2 templates" in info.stdout
    assert "R² over time, left camera:" in info.stdout
    assert "ignored (ground truth, plan output)" not in info.stdout
    details = json.loads(tpi("info", out, "--json").stdout)
    assert [p["rank"] for p in details["plans"]] == [1, 2]
    assert details["plans"][0]["metrics"]["r2_time_left"] > 0.5
    uses = {t["topic"]: t["use"] for t in details["topics"]}
    assert uses["/tpi/plan/info"].startswith("plan output")
    assert uses["/tpi/ground_truth/markers"] == "ignored (ground truth)"


def test_rerun_without_a_display_points_at_serve_and_exits_0(
    samples: dict[str, Path], store: Path, tmp_path: Path
) -> None:
    result = tpi("plan", "--task", samples["task_exp5_subj02.mcap"], "--store", store,
                 "--out", tmp_path / "p.mcap", "--rerun",
                 unset=("DISPLAY", "WAYLAND_DISPLAY"))  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "p.mcap").exists()
    assert f"tpi-logs view --serve {tmp_path / 'p.mcap'}" in result.stderr


def test_ingest_json(samples: dict[str, Path], tmp_path: Path) -> None:
    logs = [samples["exp1_subj02"], samples["task_exp5_subj02.mcap"]]
    result = tpi("ingest", *logs, "--store", tmp_path / "s.sqlite", "--json")
    assert result.returncode == 0, result.stderr
    demo, task = json.loads(result.stdout)  # stdout is the JSON alone
    assert (demo["result"], demo["experiment"], demo["subject"]) == ("ingested", 1, 2)
    assert len(demo["id"]) == 12 and demo["steps"] > 10
    assert task["result"] == "skipped" and task["id"] is None and "task" in task["reason"]
