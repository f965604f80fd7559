"""Template selection: score every stored template for a task and rank them, best first.

The paper leaves template selection to future work; this is the scoring the planner uses when no
template is named, and whose ranking ``--top N`` and ``--fuse K`` draw on.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from tpi_logs import compiled
from tpi_logs.errors import TpiError
from tpi_logs.imitation.correspond import (
    EVIDENCE,
    Correspondence,
    Evidence,
    Matchable,
    correspond,
    matchable,
    weakest,
)
from tpi_logs.imitation.correspond_kernels import layout_rows
from tpi_logs.imitation.correspond_row import correspond_row
from tpi_logs.imitation.warp import fit_warp, fit_warps
from tpi_logs.template import CAMERAS, Scene, Template

MATCH_SCALE = 5.0
"""Verified matches at which the match term reaches 1 - 1/e; it saturates beyond ~15."""
BENDING_SCALE = 0.05
"""Layout bending energy (dimensionless, ``layout_bending``) at which smoothness is 1/2."""
LABEL_BONUS = 1.0
"""Added when the template's experiment is the one asked for; it outweighs any geometric score."""
LAYOUT_PAIRS = 4
"""Spread-out verified pairs per role that, with the start pairs, stand for the scene layout."""


@dataclass
class CameraScore:
    """One camera's evidence: its correspondence, the three score terms and their product."""

    correspondence: Correspondence
    bending_energy: float
    match: float
    inliers: float
    smoothness: float

    @property
    def score(self) -> float:
        return self.match * self.inliers * self.smoothness


@dataclass
class TemplateScore:
    """How well one template fits the task; ``index`` is its position in the input sequence."""

    index: int
    template: Template
    score: float
    label_match: bool
    cameras: dict[str, CameraScore] = field(default_factory=dict)
    problem: str = ""  # why the template cannot be used for this task ("" when usable)

    @property
    def usable(self) -> bool:
        return not self.problem

    @property
    def verified(self) -> int:
        """Verified feature matches summed over the cameras."""
        return sum(c.correspondence.verified for c in self.cameras.values())

    @property
    def evidence(self) -> Evidence:
        """The weakest evidence any camera's correspondence rests on (``correspond.EVIDENCE``)."""
        return weakest(c.correspondence.evidence for c in self.cameras.values())

    @property
    def confidence(self) -> float:
        """The lowest confidence over the cameras (1 for verified feature matches)."""
        return min((c.correspondence.confidence for c in self.cameras.values()), default=0.0)


def score_template(
    template: Template,
    task: Scene,
    *,
    experiment: int | None = None,
    cameras: Sequence[str] = CAMERAS,
    index: int = 0,
    **correspond_options: object,
) -> TemplateScore:
    """Score one template for ``task``: the mean over ``cameras`` of match × inliers × smoothness,
    plus ``LABEL_BONUS`` when its experiment is ``experiment``.

    match = 1 - exp(-v / MATCH_SCALE) for v verified matches: evidence that the template shows
    the same objects, saturating because beyond ~15 matches more adds no information. inliers =
    the RANSAC inlier ratio: the share of descriptor matches that agree on one motion, low when
    similar-looking features are arranged differently. smoothness = 1 / (1 + E / BENDING_SCALE)
    with E the bending energy of the layout warp (``layout_bending``): how far the task's start
    and target must be bent, beyond an affine map, to fit the template — the distortion the
    imitated path will inherit. A camera with too few pairs makes the template unusable.
    """
    (score,) = score_pairs(
        [(template, task)], experiment=experiment, cameras=cameras, **correspond_options
    )
    score.index = index
    return score


Sides = Mapping[str, Matchable]
"""A scene's ``correspond.matchable`` per camera, made once for all the pairs it is in."""


def scene_sides(scene: Scene, cameras: Sequence[str] = CAMERAS) -> dict[str, Matchable]:
    """``matchable(scene, camera)`` for each of ``cameras`` the scene has features in."""
    return {c: matchable(scene, c) for c in cameras if c in scene.features}


def score_pairs(
    pairs: Sequence[tuple[Template, Scene]],
    *,
    experiment: int | None = None,
    cameras: Sequence[str] = CAMERAS,
    sides: Sequence[tuple[Sides, Sides]] | None = None,
    **correspond_options: object,
) -> list[TemplateScore]:
    """``score_template`` of each (template, task scene) pair, ``index`` its position; equal to
    the loop. ``sides`` are each pair's (template, task) ``scene_sides``, when one scene is in
    many pairs (a task scored against every template, a template against every task); the
    layout warps of all pairs are fitted in one batch per number of control points."""
    scores = [
        TemplateScore(n, template, 0.0, experiment is not None
                      and template.labels.experiment == experiment)
        for n, (template, _) in enumerate(pairs)
    ]  # fmt: skip
    made = _correspondences(pairs, cameras, sides, correspond_options)
    corrs = []
    for result, per_camera in zip(scores, made, strict=True):
        for camera in cameras:
            if camera not in per_camera:
                break
            corr = per_camera[camera]
            if isinstance(corr, TpiError):
                result.problem = str(corr)
                break
            corrs.append((result, camera, corr))
    energies = layout_bendings([corr for _, _, corr in corrs])
    for (result, camera, corr), energy in zip(corrs, energies, strict=True):
        result.cameras[camera] = CameraScore(
            correspondence=corr,
            bending_energy=energy,
            match=1.0 - float(np.exp(-corr.verified / MATCH_SCALE)),
            inliers=corr.inlier_ratio,
            smoothness=1.0 / (1.0 + energy / BENDING_SCALE),
        )
    for result in scores:
        if result.usable:
            geometric = float(np.mean([c.score for c in result.cameras.values()]))
            result.score = geometric + (LABEL_BONUS if result.label_match else 0.0)
    return scores


def _correspondences(
    pairs: Sequence[tuple[Template, Scene]],
    cameras: Sequence[str],
    sides: Sequence[tuple[Sides, Sides]] | None,
    options: dict[str, object],
) -> list[dict[str, Correspondence | TpiError]]:
    """Per pair, camera by camera in order, its correspondence or the error that ends its
    cameras (no camera after it is computed, as in a loop of ``correspond``). The pairs of one
    template whose sides are prepared go through ``correspond_row`` together."""
    made: list[dict[str, Correspondence | TpiError]] = [{} for _ in pairs]
    rows: dict[int, list[int]] = {}
    for n, (template, _) in enumerate(pairs):
        rows.setdefault(id(template), []).append(n)
    for members in rows.values():
        template = pairs[members[0]][0]
        for camera in cameras:
            live = [n for n in members if not _failed(made[n])]
            both = {n: _sides_of(sides, n, camera) for n in live}
            t_side = both[live[0]][0] if live else None
            batch = [n for n in live if both[n][0] is t_side and both[n][1] is not None]
            if t_side is not None and len(batch) > 1:
                found = correspond_row(
                    template.scene,
                    [pairs[n][1] for n in batch],
                    camera,
                    t_side,
                    [both[n][1] for n in batch],  # type: ignore[misc]
                    markers=template.marker_names,
                    **options,  # type: ignore[arg-type]
                )
                for n, corr in zip(batch, found, strict=True):
                    made[n][camera] = corr
            for n in live:
                if camera not in made[n]:
                    made[n][camera] = _correspond(pairs[n], camera, both[n], options)
    return made


def _failed(cameras: dict[str, Correspondence | TpiError]) -> bool:
    return any(isinstance(c, TpiError) for c in cameras.values())


def _sides_of(
    sides: Sequence[tuple[Sides, Sides]] | None, n: int, camera: str
) -> tuple[Matchable | None, Matchable | None]:
    if sides is None:
        return None, None
    return sides[n][0].get(camera), sides[n][1].get(camera)


def _correspond(
    pair: tuple[Template, Scene],
    camera: str,
    both: tuple[Matchable | None, Matchable | None],
    options: dict[str, object],
) -> Correspondence | TpiError:
    template, task = pair
    try:
        return correspond(
            template.scene,
            task,
            camera,
            markers=template.marker_names,
            sides=both if None not in both else None,  # type: ignore[arg-type]
            **options,  # type: ignore[arg-type]
        )
    except TpiError as exc:
        return exc


def score_templates(
    templates: Sequence[Template],
    task: Scene,
    *,
    experiment: int | None = None,
    cameras: Sequence[str] = CAMERAS,
    **correspond_options: object,
) -> list[TemplateScore]:
    """Every template scored for ``task`` (see ``score_template``), usable ones first, then by
    the evidence they rest on (verified feature matches before relaxed ones, before the scene
    layout, before the start pairs alone), then best first.

    Ties keep the input order, so the ranking is deterministic.
    """
    task_sides = scene_sides(task, cameras)
    scores = score_pairs(
        [(t, task) for t in templates],
        experiment=experiment,
        cameras=cameras,
        sides=[(scene_sides(t.scene, cameras), task_sides) for t in templates],
        **correspond_options,
    )
    return sorted(scores, key=rank_key)


def rank_key(score: TemplateScore) -> tuple[bool, int, float, int]:
    """The sort key of ``score_templates``: usable, evidence, score (high first), input order."""
    return (not score.usable, EVIDENCE.index(score.evidence), -score.score, score.index)


def fusion_weights(scores: Sequence[TemplateScore]) -> list[float]:
    """The scores as fusion weights; equal weights when every score is 0 (all plans rest on the
    scene layout or the start pairs, where the match term is 0)."""
    weights = [max(float(s.score), 0.0) for s in scores]
    return weights if sum(weights) > 0 else [1.0] * len(weights)


def layout_bending(corr: Correspondence) -> float:
    """Bending energy of the warp through the start pairs and a few spread-out verified pairs.

    Fitting all matches would measure mostly their pixel noise (many close control points bend
    the spline between them); ``LAYOUT_PAIRS`` far-apart pairs per role keep the scene's layout.
    """
    return fit_warp(*_layout_pairs(corr)).bending_energy


def layout_bendings(corrs: Sequence[Correspondence]) -> list[float]:
    """``layout_bending`` of each correspondence, equal to the loop: the warps of one number of
    control points are fitted together (``warp.fit_warps``)."""
    pairs = [_layout_pairs(c) for c in corrs]
    groups: dict[tuple[int, ...], list[int]] = {}
    for n, (source, _) in enumerate(pairs):
        groups.setdefault(source.shape, []).append(n)
    energies = [0.0] * len(pairs)
    for group in groups.values():
        batch = fit_warps(np.stack([pairs[n][0] for n in group]),
                          np.stack([pairs[n][1] for n in group]))  # fmt: skip
        for n, energy in zip(group, batch.bending_energy.tolist(), strict=True):
            energies[n] = energy
    return energies


def _layout_pairs(corr: Correspondence) -> tuple[np.ndarray, np.ndarray]:
    """The control pairs of the layout warp: the start pairs, then per role the spread ones
    (compiled, ``correspond_kernels.layout_rows``, once the kernels are ready: the same rows)."""
    points, roles, index = corr.template_points, corr.roles, corr.template_index
    if (
        points.dtype == np.float64 and roles.dtype == np.uint8 and index.dtype == np.int64
        and compiled.ready()
    ):  # fmt: skip
        sel = layout_rows(index, roles, np.ascontiguousarray(points), LAYOUT_PAIRS)
    else:
        sel = _layout_rows(corr)
    return corr.template_points[sel], corr.task_points[sel]


def _layout_rows(corr: Correspondence) -> np.ndarray:
    """``_layout_pairs``'s rows in numpy."""
    feature = corr.template_index >= 0
    rows = [np.flatnonzero(~feature)]
    for role in sorted(set(corr.roles[feature].tolist())):  # np.unique loads numpy.ma
        group = np.flatnonzero(feature & (corr.roles == role))
        rows.append(group[_spread(corr.template_points[group], LAYOUT_PAIRS)])
    return np.concatenate(rows)


def _spread(points: np.ndarray, n: int) -> np.ndarray:
    """Indices of up to ``n`` points chosen by farthest-point sampling from the centroid."""
    chosen = [int(np.argmax(np.linalg.norm(points - points.mean(0), axis=1)))]
    if min(n, len(points)) > 1:
        distances = np.linalg.norm(points[:, None] - points[None], axis=2)
        gap = distances[:, chosen[0]]
        while len(chosen) < min(n, len(points)):
            chosen.append(int(np.argmax(gap)))
            gap = np.minimum(gap, distances[:, chosen[-1]])
    return np.array(chosen, dtype=np.int64)
