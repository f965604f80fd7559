"""The task scenes of a study and what decides its plans.

A ``TaskCase`` is one task scene with the human hand path recorded in it; by default the tasks are
the stored demonstrations' own scenes (``cases_of_templates``), or scenes read from task logs
(``task_cases``). ``StudyOptions`` holds the planner settings of every plan in the study.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tpi_logs.choices import ROUTES, Route, check
from tpi_logs.errors import InvalidArgumentError
from tpi_logs.imitation.cloud import check_cloud
from tpi_logs.imitation.correspond import Matchable
from tpi_logs.imitation.select import scene_sides
from tpi_logs.template import CAMERAS, Labels, Scene, Template, hand_index

MM = 1000.0
"""3-D paths are compared in millimetres."""
MAX_FUSE = 100
"""Most templates a fused plan of the study may combine."""


@dataclass
class TaskCase:
    """One task scene and the human hand path recorded in it (``None``: metrics are missing).

    ``human`` holds ``left``/``right`` (q, 2) px and ``3d`` (q, 3) mm; ``own`` is the id of the
    template that is this scene's demonstration (its self-mapping), "" for task logs.
    """

    name: str
    labels: Labels
    scene: Scene
    human: dict[str, np.ndarray] | None
    own: str = ""
    _sides: dict[str, Matchable] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )
    memo: dict[Any, Any] = field(default_factory=dict, init=False, repr=False, compare=False)
    """Per-scene inputs of the study's plans, made once per process (``rows._inputs``)."""

    def sides(self) -> dict[str, Matchable]:
        """The scene's features prepared for matching (``select.scene_sides``), made once."""
        if not self._sides:
            self._sides.update(scene_sides(self.scene))
        return self._sides

    def cameras_key(self) -> tuple:
        """What ``planning.task.camera_mismatch`` reads of the scene's cameras, as a dict key."""
        cal = self.scene.calibration
        return tuple((c.width, c.height, np.asarray(c.P).tobytes()) for c in (cal.left, cal.right))


@dataclass(frozen=True)
class StudyOptions:
    """What decides the study's plans (the planner's defaults are the paper's)."""

    radius: float = 2.0
    grid: float = 1.0
    lam: float = 0.0
    route: Route = "dp"
    max_iterations: int = 10
    fuse: int = 0  # K > 1: also a fused plan of the K best other templates per task
    baseline: bool = True  # also the DMP baseline, when movement_primitives is installed
    plan_paths: bool = True  # keep the left-camera plans (for the Fig. 3 plot)

    def check(self) -> None:
        """Refuse settings that cannot make bounded plans: an ``InvalidArgumentError`` naming the
        option."""
        check("route", self.route, ROUTES)
        check_cloud(self.radius, self.grid, 2)
        if not (math.isfinite(self.lam) and self.lam >= 0):
            raise InvalidArgumentError(
                f"lam {self.lam!r}: must be a finite number >= 0", argument="lam"
            )
        if not 0 <= self.fuse <= MAX_FUSE:
            raise InvalidArgumentError(
                f"fuse {self.fuse}: must be between 0 and {MAX_FUSE}", argument="fuse"
            )
        if not 1 <= self.max_iterations <= 1000:
            raise InvalidArgumentError(
                f"max_iterations {self.max_iterations}: must be between 1 and 1000",
                argument="max_iterations",
            )

    def planner(self) -> dict[str, Any]:
        return {
            "lam": self.lam,
            "radius": self.radius,
            "grid": self.grid,
            "route": self.route,
            "max_iterations": self.max_iterations,
        }


def human_of(template: Template) -> dict[str, np.ndarray]:
    """The hand path of a demonstration: per camera px and 3-D mm."""
    return hand_paths(template.paths, template.path_3d, hand_index(template.marker_names))


def hand_paths(
    paths: dict[str, np.ndarray], path_3d: np.ndarray, hand: int
) -> dict[str, np.ndarray]:
    """Marker ``hand`` of tracked paths (p, m, ·): per camera px and ``3d`` mm."""
    human = {c: np.asarray(paths[c][:, hand], float) for c in CAMERAS}
    human["3d"] = np.asarray(path_3d[:, hand], float) * MM
    return human


def cases_of_templates(templates: Sequence[Template]) -> list[TaskCase]:
    """The default tasks: the demonstrations' own scenes, their recorded paths the human paths."""
    return [TaskCase(t.id, t.labels, t.scene, human_of(t), own=t.id) for t in templates]


def task_cases(paths: Sequence[Path]) -> list[TaskCase]:
    """Task scenes read from logs; a log whose arm never moves has no human path."""
    from tpi_logs.ingest.build import read_scene
    from tpi_logs.ingest.paths import find_logs

    cases = []
    for path in find_logs(paths):
        scene, track, labels = read_scene(path)
        human = None
        if track is not None:
            human = hand_paths(track.paths, track.path_3d, hand_index(track.marker_names))
        cases.append(TaskCase(str(path), labels, scene, human))
    return cases
