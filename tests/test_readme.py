"""The README's Python example runs as printed and does what the text says."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parent.parent / "README.md"


def test_the_planner_example_runs_and_meets_its_waypoint() -> None:
    [code] = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    scope: dict[str, object] = {}
    exec(compile(code, str(README), "exec"), scope)
    plan, task_points = scope["plan"], scope["task_points"]
    assert plan.converged and plan.ipa_iterations >= 1
    np.testing.assert_allclose(plan.path[0], task_points[0], atol=1e-9)  # the task start
    assert np.linalg.norm(plan.path - [160, 140], axis=1).min() <= 2.5
