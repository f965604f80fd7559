"""The DMP baseline of the study (``movement_primitives``, the ``bench`` extra).

The template's 3-D hand path is imitated by a DMP, started at the task's rest hand and aimed at
the template's end moved with the target; the 3-D path is projected for the image spaces.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tpi_logs.evaluation.cases import MM, TaskCase
from tpi_logs.evaluation.cells import Cell, Measured, failed, new_cell
from tpi_logs.evaluation.geometry import triangulate_many
from tpi_logs.imitation.select import TemplateScore
from tpi_logs.template import CAMERAS, Role, Template, hand_index
from tpi_logs.vision.stereo import project


def dmp_available() -> bool:
    """True when the ``bench`` extra (movement_primitives) is installed."""
    try:
        import movement_primitives.dmp  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass
class LinearDMP:
    """A DMP imitating one path, evaluated for any start and goal by superposition.

    The DMP's transformation system is linear in (start, goal) for fixed weights, dimension by
    dimension, so three runs (as imitated, start + 1, goal + 1) give every other start and goal
    exactly: Y = Y₀ + a(t)·Δstart + b(t)·Δgoal. Its dimensions are independent systems (each
    fits its own weights and integrates on its own), so the three runs are made as one
    ``open_loop`` of a DMP of the path three times side by side (3d dimensions): one pass of
    movement_primitives' integration loop instead of three (the runs agree to ~1e-15 relative).
    """

    start: np.ndarray  # (d,)
    goal: np.ndarray  # (d,)
    base: np.ndarray  # (p, d)
    per_start: np.ndarray  # (p, d)
    per_goal: np.ndarray  # (p, d)

    @classmethod
    def imitate(cls, path: np.ndarray, dt: float) -> LinearDMP:
        """Imitate ``path`` (p, d) sampled every ``dt`` seconds (movement_primitives ``DMP``)."""
        from movement_primitives.dmp import DMP

        path = np.asarray(path, float)
        p, d = path.shape
        duration = dt * (p - 1)
        dmp = DMP(
            n_dims=3 * d, execution_time=duration, dt=dt, n_weights_per_dim=20, int_dt=dt / 10
        )
        dmp.imitate(np.linspace(0.0, duration, p), np.tile(path, 3))
        start, goal = path[0], path[-1]
        ones = np.ones(d)
        dmp.configure(
            start_y=np.concatenate([start, start + ones, start]),
            goal_y=np.concatenate([goal, goal, goal + ones]),
        )
        runs = dmp.open_loop()[1][:p]
        base = runs[:, :d]
        return cls(start, goal, base, runs[:, d : 2 * d] - base, runs[:, 2 * d :] - base)

    def __call__(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The DMP path (p, d) from ``start`` to ``goal``."""
        return (
            self.base + self.per_start * (start - self.start) + self.per_goal * (goal - self.goal)
        )


def task_goal(template_end: np.ndarray, score: TemplateScore, camera: str) -> np.ndarray:
    """The template's end point moved with the target: by the mean displacement of its matches."""
    corr = score.cameras[camera].correspondence
    target = corr.roles == int(Role.TARGET)
    if not target.any():
        return np.asarray(template_end, float)
    shift = (corr.task_points[target] - corr.template_points[target]).mean(0)
    return np.asarray(template_end, float) + shift


def baseline_row(
    template: Template, tasks: Sequence[TaskCase], scores: list[TemplateScore], usable: list[int]
) -> tuple[list[Cell], list[Measured]]:
    """DMP cells: imitate the template's 3-D hand path, start at the task's rest hand, goal at the
    template's end moved with the target (per camera, triangulated); projected for the images.
    Returns the cells and those still to be measured."""
    hand = hand_index(template.marker_names)
    dt = float(np.median(np.diff(template.stamps))) * 1e-9 if len(template.stamps) > 1 else 0.05
    dmp = LinearDMP.imitate(template.path_3d[:, hand], dt)
    ends = {
        j: [task_goal(template.paths[c][-1, hand], scores[j], c)[None] for c in CAMERAS]
        for j in usable
    }
    goals = dict(
        zip(ends, triangulate_many([(*e, tasks[j].scene) for j, e in ends.items()]), strict=True)
    )
    cells, planned = [], []
    for j, task in enumerate(tasks):
        cell = new_cell(template, task, "dmp")
        cells.append(cell)
        if j not in goals:
            failed(cell, scores[j].problem)
            continue
        goal = goals[j]
        start = np.asarray(task.scene.start_3d, float)[hand]
        if not (np.isfinite(goal).all() and np.isfinite(start).all()):
            failed(cell, "dmp: the task start or goal does not triangulate")
            continue
        planned.append((cell, task, start, goal[0]))
    if not planned:
        return cells, []
    # every task's DMP path at once (the superposition is elementwise: each path's own bits)
    xyz = dmp(
        np.stack([p[2] for p in planned])[:, None], np.stack([p[3] for p in planned])[:, None]
    )
    images = _projected(xyz, [task for _, task, _, _ in planned])
    measured = [
        (cell, {**images[n], "3d": xyz[n] * MM}, task)
        for n, (cell, task, _, _) in enumerate(planned)
    ]
    return cells, measured


def _projected(xyz: np.ndarray, tasks: Sequence[TaskCase]) -> list[dict[str, np.ndarray]]:
    """Each path of ``xyz`` (k, p, 3) in its task's cameras (``project``): the tasks of one
    camera pair in one call, whose stacked product is each path's own."""
    out: list[dict[str, np.ndarray]] = [{} for _ in tasks]
    groups: dict[bytes, list[int]] = {}
    for n, task in enumerate(tasks):
        cal = task.scene.calibration
        groups.setdefault(cal.left.P.tobytes() + cal.right.P.tobytes(), []).append(n)
    for members in groups.values():
        cals = tasks[members[0]].scene.calibration.cameras
        for camera in CAMERAS:
            pixels = project(xyz[members], cals[camera])
            for n, path in zip(members, pixels, strict=True):
                out[n][camera] = path
    return out
