"""PNG figures of the study: heatmaps of Tables II–IV and the paper's Fig. 3 (matplotlib, Agg).

Fig. 3: per output experiment, the bounding polygon (convex hull) of the human demonstrations'
hand paths in the left camera and the generated paths of the cross-validation as red points.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from tpi_logs.atomic import atomic_path
from tpi_logs.choices import METRICS
from tpi_logs.errors import TpiError
from tpi_logs.evaluation.cells import metric_key
from tpi_logs.evaluation.report import Summary

TITLES = {"apd": "Table II: mean APD", "msd": "Table III: mean MSD", "r2": "Table IV: mean R²"}
FIG3_POINTS = 4000
"""Generated path points drawn per experiment at most (evenly subsampled)."""


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise TpiError("plots need matplotlib: pip install matplotlib") from None
    return plt


def _save(fig, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")


def heatmaps(
    summary: Summary,
    out_dir: Path,
    *,
    method: str = "tpi",
    space: str = "left",
    basis: str = "time",
) -> list[Path]:
    """``heatmap_<metric>_<space>_<basis>.png`` for APD, MSD and R²: rows output, columns input."""
    plt = _pyplot()
    exps = list(summary.experiments)
    cells = summary.matrix.get(method, {})
    written = []
    for metric in METRICS:
        values = cells.get(metric_key(metric, basis, space), {})
        grid = np.array(
            [[np.nan if values.get((o, i)) is None else values[(o, i)] for i in exps] for o in exps]
        )
        fig, ax = plt.subplots(figsize=(4.6, 3.9))
        cmap = "viridis" if metric == "r2" else "magma_r"
        image = ax.imshow(
            grid, cmap=cmap, vmin=0 if metric == "r2" else None, vmax=1 if metric == "r2" else None
        )
        for (o, i), v in np.ndenumerate(grid):
            if np.isfinite(v):
                text = f"{v:.2f}" if metric == "r2" else f"{v:.3g}"
                ax.text(i, o, text, ha="center", va="center", fontsize=7, color="white")
        ax.set_xticks(range(len(exps)), [f"Exp {e}" for e in exps], fontsize=8)
        ax.set_yticks(range(len(exps)), [f"Exp {e}" for e in exps], fontsize=8)
        ax.set_xlabel("input (template) experiment")
        ax.set_ylabel("output (task) experiment")
        ax.set_title(f"{TITLES[metric]} ({method}, {space}, {basis})", fontsize=9)
        fig.colorbar(image, ax=ax, shrink=0.8)
        path = out_dir / f"heatmap_{metric}_{space}_{basis}.png"
        _save(fig, path)
        plt.close(fig)
        written.append(path)
    return written


def figure3(
    human: Iterable[tuple[int, np.ndarray]],
    generated: Iterable[tuple[int, int, np.ndarray]],
    path: Path,
    *,
    experiments: Sequence[int] = (1, 2, 3, 4, 5),
    image_size: tuple[int, int] = (320, 240),
) -> Path:
    """Fig. 3: per experiment, the human paths' convex hull (blue) and generated points (red).

    ``human`` yields (experiment, (q, 2) px hand path); ``generated`` yields (input experiment,
    output experiment, (p, 2) px plan), left camera; points are drawn in their output experiment.
    The axes show the image (``image_size`` width, height), so stray plans do not rescale them.
    """
    from scipy.spatial import ConvexHull, QhullError

    plt = _pyplot()
    hull_points: dict[int, list[np.ndarray]] = {e: [] for e in experiments}
    for exp, points in human:
        if exp in hull_points:
            hull_points[exp].append(np.asarray(points, float))
    made: dict[int, list[np.ndarray]] = {e: [] for e in experiments}
    for _, out, points in generated:
        if out in made:
            made[out].append(np.asarray(points, float))
    fig, axes = plt.subplots(1, len(experiments), figsize=(3.2 * len(experiments), 3.0))
    for ax, exp in zip(np.atleast_1d(axes), experiments, strict=True):
        if made[exp]:
            pts = np.concatenate(made[exp])
            pts = pts[np.isfinite(pts).all(1)]
            step = max(1, len(pts) // FIG3_POINTS)
            ax.scatter(pts[::step, 0], pts[::step, 1], s=1, c="red", alpha=0.4, label="generated")
        if hull_points[exp]:
            pts = np.concatenate(hull_points[exp])
            pts = pts[np.isfinite(pts).all(1)]
            try:
                ring = pts[ConvexHull(pts).vertices]
                ring = np.vstack([ring, ring[:1]])
                ax.fill(ring[:, 0], ring[:, 1], color="tab:blue", alpha=0.25, label="human hull")
                ax.plot(ring[:, 0], ring[:, 1], color="tab:blue", lw=1)
            except QhullError:
                ax.plot(pts[:, 0], pts[:, 1], color="tab:blue", lw=1)
        ax.set_title(f"Exp {exp}", fontsize=9)
        ax.set_xlim(0, image_size[0])
        ax.set_ylim(image_size[1], 0)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
    for ax in np.atleast_1d(axes):
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
            break
    fig.suptitle("Fig. 3 (as in the paper): human bounding polygon and generated paths, left px")
    _save(fig, path)
    plt.close(fig)
    return path
