"""The paper's correspondence function f_c: which template control points map to which task points.

Descriptor matches (ratio test, mutual check) between the steering features of the two scenes are
verified per role by RANSAC on a low-order model, so that one wrong match cannot tear the warp;
background features never steer (paper, III). The start pair, hand to hand at rest, is always
included, and so are the rest positions of anchor markers such as the nearly fixed shoulder.

When too few verified pairs are found, the planner still plans from the evidence there is, and
says what the plan rests on (``Correspondence.evidence``, a ``confidence``): ``"relaxed"`` matches
(Lowe's ratio ``RELAXED_RATIO``, mutual, more distinct verified pairs than RANSAC's minimal
sample), else the scene
``"layout"`` (the median position of each steering role's features in both scenes paired, with the
start pairs: the target moved as a whole), else the ``"start"`` pairs alone (the template path
moved with the resting arm). ``fallback=False`` keeps only verified feature matches.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import cv2
import numpy as np

from tpi_logs import compiled
from tpi_logs.errors import InvalidArgumentError, NoTemplateError
from tpi_logs.imitation.correspond_kernels import distinct_mask
from tpi_logs.template import CAMERAS, MARKERS, Features, Role, Scene, hand_index
from tpi_logs.vision.stereo import stereo_match, triangulate

STEERING_ROLES: tuple[Role, ...] = (Role.TARGET, Role.WAYPOINT)
"""Feature roles that become control points; all others are left out of matching."""

REJECTION_REASONS: tuple[str, ...] = (
    "background",
    "ratio",
    "mutual",
    "ransac",
    "stereo",
    "duplicate",
)
"""Why a template feature did not become a control point; ``stereo`` only in 3-D."""
WORLD = "world"
"""The pseudo-camera of 3-D correspondences (metres, left optical frame)."""

Model = Literal["similarity", "affine"]
_MIN_SAMPLE: dict[str, int] = {"similarity": 2, "affine": 3}

Evidence = Literal["features", "relaxed", "layout", "start"]
"""What a correspondence rests on, most reliable first (see the module docstring)."""
EVIDENCE: tuple[Evidence, ...] = ("features", "relaxed", "layout", "start")
CONFIDENCE: dict[Evidence, float] = {
    "features": 0.98,
    "relaxed": 0.97,
    "layout": 0.78,
    "start": 0.1,
}
"""Confidence of a plan by the evidence it rests on, in [0, 1]: the share of such plans with
R² > 0.7 (left camera, time basis) in the sample world's 75×75 study (5163, 70 and 392 cells; no
cell there rested on the start pairs alone, whose value is a prior). A prior, not a guarantee."""


def weakest(evidence: Iterable[Evidence]) -> Evidence:
    """The least reliable of several evidence tiers (``"start"`` when there are none)."""
    return max(evidence, key=EVIDENCE.index, default="start")


RELAXED_RATIO = 0.95
"""Lowe's ratio of the relaxed matching tier (mutual check and RANSAC as in the strict one)."""


@dataclass
class Correspondence:
    """k control point pairs in one camera (or ``"world"``, 3-D), start pairs first.

    ``template_index``/``task_index`` index the scene's ``features[camera]``; start and anchor pairs
    have index -1 and role ``START``. ``rejected`` counts template features by the reason they did
    not become a pair; ``candidates`` is how many matches survived ratio and mutual checks.
    """

    camera: str
    template_points: np.ndarray  # (k, d)
    task_points: np.ndarray  # (k, d)
    roles: np.ndarray  # (k,) uint8, values of Role
    template_index: np.ndarray  # (k,) int64
    task_index: np.ndarray  # (k,) int64
    checked: np.ndarray  # (k,) bool: confirmed by more matches than the model's minimal sample
    candidates: int = 0
    rejected: dict[str, int] = field(default_factory=lambda: dict.fromkeys(REJECTION_REASONS, 0))
    evidence: Evidence = "features"
    problem: str = ""  # why the verified feature matches did not suffice ("" when they did)

    @property
    def confidence(self) -> float:
        """The confidence of a plan resting on this correspondence (``CONFIDENCE``)."""
        return CONFIDENCE[self.evidence]

    @property
    def k(self) -> int:
        """Number of control point pairs, start pairs included."""
        return len(self.template_points)

    @property
    def verified(self) -> int:
        """Feature pairs whose motion other matches confirm (start and anchor pairs not counted).

        Matches in a role group no larger than the model's minimal sample are kept as control
        points but not counted: RANSAC cannot tell them from chance.
        """
        return int(np.count_nonzero(self.checked))

    @property
    def matched(self) -> int:
        """Feature pairs among the control points, checked or not."""
        return int(np.count_nonzero(self.template_index >= 0))

    @property
    def inlier_ratio(self) -> float:
        """Share of the ratio/mutual matches that the geometric model accepted (0 without any)."""
        if self.candidates == 0:
            return 0.0
        return (self.candidates - self.rejected["ransac"]) / self.candidates


@dataclass(frozen=True)
class _Matches:
    """Putative descriptor matches: index pairs, descriptor distances, rejection counts."""

    template_index: np.ndarray
    task_index: np.ndarray
    distance: np.ndarray
    ratio_rejected: int
    mutual_rejected: int


def match_descriptors(
    template_desc: np.ndarray, task_desc: np.ndarray, *, ratio: float = 0.8, mutual: bool = True
) -> _Matches:
    """Nearest-neighbour matches that pass Lowe's ratio test and, optionally, the mutual check."""
    template = _Group.of(np.arange(len(template_desc)), template_desc)
    task = _Group.of(np.arange(len(task_desc)), task_desc)
    return _nearest(template, task).matches(ratio, mutual)


@dataclass(frozen=True)
class _Group:
    """The features of one steering role of a ``Matchable``: their positions in its ``index``,
    descriptors as float64 (n, L), twice those and their squared norms (n,), made once."""

    rows: np.ndarray
    descriptors: np.ndarray
    twice: np.ndarray
    squared: np.ndarray

    @classmethod
    def of(cls, rows: np.ndarray, descriptors: np.ndarray) -> _Group:
        a = np.asarray(descriptors, dtype=np.float64)
        return cls(rows, a, 2.0 * a, (a * a).sum(1))


@dataclass(frozen=True)
class _Nearest:
    """Descriptor distances (n, m) of two groups and each row's nearest and second-nearest
    column (``vision.stereo.best_matches``'s rule), shared by the strict and relaxed tiers."""

    distances: np.ndarray
    best: np.ndarray  # (n,) nearest column per row
    ratio_of: np.ndarray  # (n,) nearest / second-nearest distance test operands (d1, d2)
    second: np.ndarray
    mutual: np.ndarray  # (n,) bool: the row is its nearest column's nearest row

    def matches(self, ratio: float, mutual: bool) -> _Matches:
        n = len(self.best)
        if n == 0 or self.distances.shape[1] == 0:
            empty = np.zeros(0, dtype=np.int64)
            return _Matches(empty, empty, np.zeros(0), ratio_rejected=n, mutual_rejected=0)
        passed = np.isfinite(self.ratio_of) & (self.ratio_of < ratio * self.second)
        keep = passed & self.mutual if mutual else passed
        i = np.flatnonzero(keep)
        j = self.best[i]
        ratio_kept = int(np.count_nonzero(passed))
        return _Matches(
            i.astype(np.int64),
            j.astype(np.int64),
            self.distances[i, j],
            ratio_rejected=n - ratio_kept,
            mutual_rejected=ratio_kept - len(i),
        )


def _nearest(a: _Group, b: _Group) -> _Nearest:
    """``_Nearest`` of template group ``a`` (rows) against task group ``b`` (columns); the
    distances are ``vision.stereo.descriptor_distances``, operation for operation."""
    sq = a.squared[:, None] + b.squared[None, :] - a.twice @ b.descriptors.T
    distances = np.sqrt(np.maximum(sq, 0.0))
    n, m = distances.shape
    if n == 0 or m == 0:
        empty = np.zeros(n, dtype=np.intp)
        return _Nearest(distances, empty, np.zeros(n), np.zeros(n), np.zeros(n, bool))
    rows = np.arange(n)
    best = np.argmin(distances, axis=1)
    d1 = distances[rows, best]
    d2 = np.partition(distances, 1, axis=1)[:, 1] if m > 1 else np.full(n, np.inf)
    mutual = np.argmin(distances, axis=0)[best] == rows
    return _Nearest(distances, best, d1, d2, mutual)


def verify_matches(
    template_points: np.ndarray,
    task_points: np.ndarray,
    *,
    model: Model = "similarity",
    threshold: float = 4.0,
) -> np.ndarray:
    """Boolean inlier mask of a RANSAC fit of ``model`` (OpenCV, deterministic).

    Points ``(n, 2)`` use a 2-D ``model``; points ``(n, 3)`` a 3-D affine map (``threshold`` then
    in metres). With no more matches than the minimal sample nothing can be checked: all kept.
    The 2-D fits skip OpenCV's Levenberg-Marquardt refinement (``refineIters=0``): it refines
    only the matrix, after the inliers are chosen, and the matrix is not used here (the mask is
    the same; the refinement was ~85% of the call's time).
    """
    n, dim = np.shape(template_points)
    if n < minimal_sample(model, dim) + 1:
        return np.ones(n, dtype=bool)
    src = np.ascontiguousarray(template_points, dtype=np.float32)
    dst = np.ascontiguousarray(task_points, dtype=np.float32)
    if dim == 3:
        _, matrix, inliers = cv2.estimateAffine3D(
            src, dst, ransacThreshold=float(threshold), confidence=0.999
        )
    else:
        estimate = cv2.estimateAffinePartial2D if model == "similarity" else cv2.estimateAffine2D
        matrix, inliers = estimate(
            src,
            dst,
            method=cv2.RANSAC,
            ransacReprojThreshold=float(threshold),
            maxIters=2000,
            confidence=0.999,
            refineIters=0,
        )
    if matrix is None or inliers is None:
        return np.zeros(n, dtype=bool)
    return inliers.ravel().astype(bool)


def minimal_sample(model: Model, dim: int) -> int:
    """Matches that determine ``model`` exactly (3-D: always the 4 of an affine map)."""
    if model not in _MIN_SAMPLE:
        raise InvalidArgumentError(
            f"unknown correspondence model {model!r} (use 'similarity' or 'affine')"
        )
    return 4 if dim == 3 else _MIN_SAMPLE[model]


def start_pairs(
    template: Scene,
    task: Scene,
    camera: str,
    anchors: Sequence[str] = ("shoulder",),
    *,
    markers: Sequence[str] = MARKERS,
) -> tuple[np.ndarray, np.ndarray]:
    """Rest positions of the hand and the ``anchors`` markers in both scenes, hand first.

    ``markers`` names the scenes' start rows (the template's marker names); the hand is the row
    of ``hand_index(markers)``. ``camera`` ``"world"`` takes the triangulated ``start_3d``. An
    anchor that is not visible (non-finite) in either scene is skipped; the hand must be seen.
    """
    if camera == WORLD:
        t_start, k_start = template.start_3d, task.start_3d
    else:
        t_start, k_start = template.start[camera], task.start[camera]
    t_start = np.asarray(t_start, dtype=np.float64)
    k_start = np.asarray(k_start, dtype=np.float64)
    markers = tuple(markers)
    rows = [hand_index(markers) if len(t_start) == len(markers) else len(t_start) - 1]
    if len(t_start) == len(markers) == len(k_start):
        for name in anchors:
            if name not in markers:
                raise InvalidArgumentError(
                    f"unknown anchor marker {name!r} (markers: {', '.join(markers)})"
                )
            if markers.index(name) not in rows:
                rows.append(markers.index(name))
    a, b = t_start[rows], k_start[rows]
    if not (np.isfinite(a[0]).all() and np.isfinite(b[0]).all()):
        raise NoTemplateError(f"{camera}: the start hand position is not known in both scenes")
    seen = np.isfinite(a).all(1) & np.isfinite(b).all(1)
    return a[seen], b[seen]


def correspond(
    template: Scene,
    task: Scene,
    camera: str,
    *,
    ratio: float = 0.8,
    mutual: bool = True,
    ransac_threshold: float = 4.0,
    model: Model = "similarity",
    anchors: Sequence[str] = ("shoulder",),
    min_separation: float = 1.0,
    min_pairs: int = 3,
    fallback: bool = True,
    markers: Sequence[str] = MARKERS,
    sides: tuple[Matchable, Matchable] | None = None,
) -> Correspondence:
    """Control point pairs template → task in one camera's image (the paper's k pairs).

    Only TARGET and WAYPOINT features are matched. Each role group is verified by its own RANSAC
    ``model`` (an object moves rigidly, but the waypoint patch need not move with the target).
    Pairs whose template or task point lies within ``min_separation`` px of an earlier pair are
    dropped (coincident control points make the thin-plate spline singular). Fewer than
    ``min_pairs`` pairs falls back to weaker evidence (module docstring) or, with
    ``fallback=False``, is a ``NoTemplateError``.

    ``sides`` are the two scenes' ``matchable(scene, camera)``, when made once for many pairs
    (the result is the same).
    """
    if camera not in CAMERAS:
        raise InvalidArgumentError(f"unknown camera {camera!r} (cameras: {', '.join(CAMERAS)})")
    for name, scene in (("template", template), ("task", task)):
        if camera not in scene.features or camera not in scene.start:
            raise InvalidArgumentError(
                f"{name} scene has no features or start for the {camera} camera"
            )
    t_side, k_side = sides or (matchable(template, camera), matchable(task, camera))
    if t_side.camera != camera or k_side.camera != camera:
        raise InvalidArgumentError(
            f"sides of the {t_side.camera} and {k_side.camera} cameras for the {camera} camera"
        )
    rejected = dict.fromkeys(REJECTION_REASONS, 0)
    rejected["background"] = len(t_side.features) - len(t_side.index)
    return _ladder(
        template,
        task,
        camera,
        t_side,
        k_side,
        rejected,
        ratio=ratio,
        mutual=mutual,
        model=model,
        threshold=ransac_threshold,
        anchors=anchors,
        markers=markers,
        min_separation=min_separation,
        min_pairs=min_pairs,
        fallback=fallback,
    )


def correspond_3d(
    template: Scene,
    task: Scene,
    *,
    ratio: float = 0.8,
    mutual: bool = True,
    ransac_threshold: float = 0.01,
    anchors: Sequence[str] = ("shoulder",),
    min_separation: float = 0.005,
    min_pairs: int = 4,
    max_dy: float = 1.5,
    fallback: bool = True,
    markers: Sequence[str] = MARKERS,
) -> Correspondence:
    """3-D control point pairs in metres (left optical frame) for ``--space world``.

    Steering features with a stereo partner (rectified epipolar match) are triangulated in each
    scene; their left descriptors are matched as in ``correspond`` and verified per role by a 3-D
    affine RANSAC (``ransac_threshold`` in metres, so depth changes do not count as outliers).
    Indices refer to the left camera's features. Start pairs come from ``start_3d``. Too few
    pairs falls back as ``correspond`` does.
    """
    rejected = dict.fromkeys(REJECTION_REASONS, 0)
    left = template.features["left"]
    steering = _steering(left)
    rejected["background"] = len(left) - len(steering)
    t_side, k_side = _stereo_side(template, max_dy), _stereo_side(task, max_dy)
    rejected["stereo"] = len(steering) - len(t_side.index)
    return _ladder(
        template,
        task,
        WORLD,
        t_side,
        k_side,
        rejected,
        ratio=ratio,
        mutual=mutual,
        model="affine",
        threshold=ransac_threshold,
        anchors=anchors,
        markers=markers,
        min_separation=min_separation,
        min_pairs=min_pairs,
        fallback=fallback,
    )


@dataclass(frozen=True)
class Matchable:
    """One scene's steering features in one camera (or ``"world"``), ready to be matched.

    Made once per scene by ``matchable`` and reused against every other scene (a study's row, a
    task scored against every stored template). ``index`` (n,) indexes ``features``, ``points``
    (n, d) are their positions (px, or metres in 3-D), ``roles`` (n,) their roles, ``groups``
    each steering role's descriptors prepared for distances.
    """

    camera: str
    index: np.ndarray
    points: np.ndarray
    features: Features
    roles: np.ndarray = field(init=False)
    groups: dict[int, _Group] = field(init=False)

    def __post_init__(self) -> None:
        roles = self.features.roles[self.index]
        object.__setattr__(self, "roles", roles)
        groups = {}
        for role in STEERING_ROLES:
            rows = np.flatnonzero(roles == role)
            groups[int(role)] = _Group.of(rows, self.features.descriptors[self.index[rows]])
        object.__setattr__(self, "groups", groups)


def matchable(scene: Scene, camera: str) -> Matchable:
    """The steering features (TARGET, WAYPOINT) of ``scene`` in ``camera``, for ``correspond``."""
    if camera not in scene.features:
        raise InvalidArgumentError(f"the scene has no features for the {camera} camera")
    features = scene.features[camera]
    keep = _steering(features)
    return Matchable(camera, keep, features.points[keep], features)


def _stereo_side(scene: Scene, max_dy: float) -> Matchable:
    """The left steering features that have a stereo partner of the same role, triangulated."""
    left, right = scene.features["left"], scene.features["right"]
    li, ri = _steering(left), _steering(right)
    a, b = stereo_match(
        left.points[li],
        left.descriptors[li],
        right.points[ri],
        right.descriptors[ri],
        scene.calibration,
        max_dy=max_dy,
    )
    same_role = left.roles[li[a]] == right.roles[ri[b]]
    a, b = a[same_role], b[same_role]
    xyz, _ = triangulate(left.points[li[a]], right.points[ri[b]], scene.calibration)
    seen = np.isfinite(xyz).all(1)
    return Matchable(WORLD, li[a][seen], xyz[seen], left)


def _assemble(
    template: Scene,
    task: Scene,
    camera: str,
    t_side: Matchable,
    k_side: Matchable,
    rejected: dict[str, int],
    *,
    ratio: float,
    mutual: bool,
    model: Model,
    threshold: float,
    anchors: Sequence[str],
    markers: Sequence[str],
    min_separation: float,
    nearest: dict[int, _Nearest],
) -> Correspondence:
    """Match per role, verify, put the start pairs first, drop near twins.

    ``nearest`` keeps each role's descriptor distances for the next tier of the same pair."""
    found: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    minimal = minimal_sample(model, t_side.points.shape[1])
    candidates = 0
    for role in STEERING_ROLES:
        a, b = t_side.groups[role], k_side.groups[role]
        if not (len(a.rows) and len(b.rows)):  # nothing to match: no feature passes the ratio
            rejected["ratio"] += len(a.rows)
            continue
        if role not in nearest:
            nearest[role] = _nearest(a, b)
        m = nearest[role].matches(ratio, mutual)
        rejected["ratio"] += m.ratio_rejected
        rejected["mutual"] += m.mutual_rejected
        i, j = a.rows[m.template_index], b.rows[m.task_index]
        candidates += len(i)
        ok = verify_matches(t_side.points[i], k_side.points[j], model=model, threshold=threshold)
        kept = int(np.count_nonzero(ok))
        rejected["ransac"] += len(ok) - kept
        if kept:
            found.append((i[ok], j[ok], m.distance[ok], np.full(kept, kept > minimal)))
    if len(found) == 1:
        i, j, distance, checked = found[0]
    elif found:
        i, j, distance, checked = (np.concatenate(parts) for parts in zip(*found, strict=True))
    else:
        i = j = np.zeros(0, dtype=np.int64)
        distance, checked = np.zeros(0), np.zeros(0, dtype=bool)
    best_first = np.argsort(distance, kind="stable")
    i, j, checked = i[best_first], j[best_first], checked[best_first]

    s_template, s_task = start_pairs(template, task, camera, anchors, markers=markers)
    n_start = len(s_template)
    template_points = np.concatenate([s_template, t_side.points[i]])
    task_points = np.concatenate([s_task, k_side.points[j]])
    keep = distinct_pairs(template_points, task_points, min_separation)
    pairs = keep[n_start:]
    i, j, checked = i[pairs], j[pairs], checked[pairs]
    rejected["duplicate"] = len(pairs) - len(i)
    starts = int(np.count_nonzero(keep[:n_start]))
    none = np.full(starts, -1, dtype=np.int64)
    return Correspondence(
        camera=camera,
        template_points=template_points[keep],
        task_points=task_points[keep],
        roles=np.concatenate([np.full(starts, int(Role.START)), t_side.roles[i]]).astype(np.uint8),
        template_index=np.concatenate([none, t_side.index[i]]).astype(np.int64),
        task_index=np.concatenate([none, k_side.index[j]]).astype(np.int64),
        checked=np.concatenate([np.zeros(starts, dtype=bool), checked]).astype(bool),
        candidates=candidates,
        rejected=rejected,
    )


def _ladder(
    template: Scene,
    task: Scene,
    camera: str,
    t_side: Matchable,
    k_side: Matchable,
    rejected: dict[str, int],
    *,
    ratio: float,
    mutual: bool,
    model: Model,
    threshold: float,
    anchors: Sequence[str],
    markers: Sequence[str],
    min_separation: float,
    min_pairs: int,
    fallback: bool,
) -> Correspondence:
    """Verified feature matches; if too few, the relaxed, layout and start tiers in turn."""
    options: dict[str, Any] = {
        "model": model,
        "threshold": threshold,
        "anchors": anchors,
        "markers": markers,
        "min_separation": min_separation,
        "nearest": {},
    }
    strict = _assemble(
        template, task, camera, t_side, k_side, rejected, ratio=ratio, mutual=mutual, **options
    )
    if strict.k >= min_pairs:
        return strict
    problem = _too_few(camera, strict, min_pairs, rejected)
    if not fallback:
        raise NoTemplateError(problem)
    relaxed = _assemble(
        template,
        task,
        camera,
        t_side,
        k_side,
        dict.fromkeys(REJECTION_REASONS, 0),
        ratio=max(ratio, RELAXED_RATIO),
        mutual=True,
        **options,
    )
    return _relaxed_or_layout(camera, t_side, k_side, strict, relaxed, problem, model=model,
                              min_pairs=min_pairs, min_separation=min_separation)  # fmt: skip


def _too_few(camera: str, strict: Correspondence, min_pairs: int, rejected: dict[str, int]) -> str:
    """What the strict tier's too few pairs say (the problem of any plan a later tier makes)."""
    return (
        f"{camera}: {strict.k} control point pairs found ({strict.matched} feature matches "
        f"+ start), at least {min_pairs} needed; rejected: {_summary(rejected)}"
    )


def _relaxed_or_layout(
    camera: str,
    t_side: Matchable,
    k_side: Matchable,
    strict: Correspondence,
    relaxed: Correspondence,
    problem: str,
    *,
    model: Model,
    min_pairs: int,
    min_separation: float,
) -> Correspondence:
    """The relaxed tier's pairs if there are enough of them, verified beyond RANSAC's minimal
    sample; else the layout tier's."""
    minimal = minimal_sample(model, t_side.points.shape[1])
    if relaxed.k >= min_pairs and relaxed.verified > minimal:
        relaxed.evidence, relaxed.problem = "relaxed", problem
        return relaxed
    return _layout(camera, t_side, k_side, strict, problem, min_separation)


def _layout(
    camera: str,
    t_side: Matchable,
    k_side: Matchable,
    strict: Correspondence,
    problem: str,
    min_separation: float,
) -> Correspondence:
    """The start pairs plus, per steering role seen in both scenes, its features' median point."""
    n_start = int(np.count_nonzero(strict.template_index < 0))
    t_rows, k_rows, roles = [], [], []
    for role in STEERING_ROLES:
        a, b = t_side.points[t_side.roles == role], k_side.points[k_side.roles == role]
        if len(a) and len(b):
            t_rows.append(np.median(a, axis=0))
            k_rows.append(np.median(b, axis=0))
            roles.append(int(role))
    dim = strict.template_points.shape[1]
    template_points = np.concatenate(
        [strict.template_points[:n_start], np.reshape(t_rows, (-1, dim))]
    )
    task_points = np.concatenate([strict.task_points[:n_start], np.reshape(k_rows, (-1, dim))])
    keep = distinct_pairs(template_points, task_points, min_separation)
    all_roles = np.concatenate([strict.roles[:n_start], np.asarray(roles, dtype=np.uint8)])
    k = len(template_points)
    return Correspondence(
        camera=camera,
        template_points=template_points[keep],
        task_points=task_points[keep],
        roles=all_roles[keep],
        template_index=np.full(k, -1, dtype=np.int64)[keep],
        task_index=np.full(k, -1, dtype=np.int64)[keep],
        checked=np.zeros(k, dtype=bool)[keep],
        candidates=strict.candidates,
        rejected=strict.rejected,
        evidence="layout" if roles and keep[n_start:].any() else "start",
        problem=problem,
    )


def distinct_pairs(template_points: np.ndarray, task_points: np.ndarray, tol: float) -> np.ndarray:
    """Mask keeping each pair unless its template or task point is within ``tol`` of a kept one.

    Compiled (``correspond_kernels.distinct_mask``, the same decisions) once the kernels are
    ready, numpy until then."""
    a = np.asarray(template_points, dtype=np.float64)
    b = np.asarray(task_points, dtype=np.float64)
    if len(a) and compiled.ready():
        return distinct_mask(np.ascontiguousarray(a), np.ascontiguousarray(b), float(tol))
    return _distinct_pairs(a, b, tol)


def _distinct_pairs(template_points: np.ndarray, task_points: np.ndarray, tol: float) -> np.ndarray:
    """``distinct_pairs`` in numpy: the distance matrices, then the greedy pass."""
    n = len(template_points)
    if n == 0:
        return np.zeros(0, dtype=bool)
    near = (_distances(template_points) < tol) | (_distances(task_points) < tol)  # (n, n)
    kept: list[int] = []
    for row, close in enumerate(near.tolist()):
        for k in kept:
            if close[k]:
                break
        else:
            kept.append(row)
    keep = np.zeros(n, dtype=bool)
    keep[kept] = True
    return keep


def _distances(points: np.ndarray) -> np.ndarray:
    """Euclidean distances (n, n) between the rows of ``points``, entry (i, j) = |p_i - p_j|
    computed as ``np.linalg.norm(p_i - p_j)`` is."""
    points = np.asarray(points, dtype=np.float64)
    diff = points[:, None, :] - points[None, :, :]
    return np.sqrt((diff * diff).sum(-1))


def _steering(features: Features) -> np.ndarray:
    """Indices of the features whose role lets them steer the warp."""
    return np.flatnonzero(np.isin(features.roles, [int(r) for r in STEERING_ROLES]))


def _summary(rejected: dict[str, int]) -> str:
    return ", ".join(f"{n} {reason}" for reason, n in rejected.items() if n) or "none"
