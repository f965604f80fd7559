"""Plans in 3-D for the study: many runs triangulated in few calls, in millimetres."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tpi_logs import compiled
from tpi_logs.evaluation.cases import MM
from tpi_logs.evaluation.kernels import triangulate_points
from tpi_logs.template import Scene
from tpi_logs.vision.smoothing import smooth_path
from tpi_logs.vision.stereo import depth_limit, triangulate


def triangulate_many(
    pairs: Sequence[tuple[np.ndarray, np.ndarray, Scene]], *, grid: float | None = None
) -> list[np.ndarray]:
    """3-D points (metres) of many runs of (left, right) points, each in its scene, one call for
    all runs of scenes with the same cameras. ``grid`` None: single points (``triangulate``, a
    few per row); otherwise the runs are lattice plans of that step, smoothed as
    ``vision.stereo.triangulate_path`` smooths them (the runs padded with NaN to one length as
    the columns of one ``smooth_path`` call, which smooths them separately), their points
    ``triangulate``'s (points deeper than ``depth_limit(stereo, grid)`` dropped, as
    ``triangulate_path`` drops them) by the compiled ``kernels.dlt_points`` (waited for: the
    same bits in every run; ``triangulate`` itself inside ``compiled.numpy_paths()``)."""
    groups: dict[bytes, list[int]] = {}
    for n, (_, _, scene) in enumerate(pairs):
        cal = scene.calibration
        groups.setdefault(cal.left.P.tobytes() + cal.right.P.tobytes(), []).append(n)
    out: list[np.ndarray] = [np.empty((0, 3))] * len(pairs)
    fast = grid is not None and compiled.ready(wait=True)  # False in compiled.numpy_paths()
    for group in groups.values():
        left, right = ([pairs[n][c] for n in group] for c in (0, 1))
        stereo = pairs[group[0]][2].calibration
        if grid is None:
            xyz, _ = triangulate(np.concatenate(left), np.concatenate(right), stereo)
            ends = np.cumsum([len(p) for p in left])[:-1]
            parts = np.split(xyz, ends)
        else:
            smooth = [smooth_path(_columns(runs), smoothing_px=grid) for runs in (left, right)]
            if fast:
                P = np.stack([stereo.left.P, stereo.right.P])
                xyz = triangulate_points(*smooth, P, depth_limit(stereo, grid))
            else:
                xyz, _ = triangulate(*smooth, stereo, min_disparity=grid)
            parts = [xyz[: len(p), k] for k, p in enumerate(left)]
        for n, part in zip(group, parts, strict=True):
            out[n] = part
    return out


def _columns(runs: Sequence[np.ndarray]) -> np.ndarray:
    """Runs (p_k, 2) as the columns of one (max p_k, k, 2) array, padded with NaN."""
    stacked = np.full((max(len(r) for r in runs), len(runs), 2), np.nan)
    for k, run in enumerate(runs):
        stacked[: len(run), k] = run
    return stacked


def with_3d(
    items: Sequence[tuple[dict[str, np.ndarray], Scene]], grid: float
) -> list[dict[str, np.ndarray]]:
    """Per-camera hand plans on a ``grid``-px lattice plus their 3-D path in mm (steps correspond
    across cameras)."""
    xyz = triangulate_many(
        [(paths["left"], paths["right"], scene) for paths, scene in items], grid=grid
    )
    return [{**paths, "3d": x * MM} for (paths, _), x in zip(items, xyz, strict=True)]
