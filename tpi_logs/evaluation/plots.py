"""PNG figures of the study: heatmaps of Tables II–IV and the paper's Fig. 3 (matplotlib, Agg).

Fig. 3: per output experiment, the bounding polygon (convex hull) of the human demonstrations'
hand paths in the left camera and the generated paths of the cross-validation as red points.
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from tpi_logs.atomic import atomic_path
from tpi_logs.choices import METRICS
from tpi_logs.errors import TpiError
from tpi_logs.evaluation.parts import iter_plans
from tpi_logs.evaluation.report import Summary
from tpi_logs.labels import METRIC_NAMES, SPACE_WORDS, fixed, unit
from tpi_logs.metrics import metric_key

TITLES = {"apd": "Table II: mean APD", "msd": "Table III: mean MSD", "r2": "Table IV: mean R²"}
FIG3_POINTS = 4000
"""Generated path points drawn per experiment at most (evenly subsampled)."""


_warming: list[threading.Thread] = []  # this process's ``warm_up_aside`` thread, if any
_kept = threading.local()  # .heatmap: this thread's reusable figure (``heatmap(reuse=True)``)


def _pyplot():
    for thread in _warming:  # a warm-up running aside ends before anything else draws
        if thread is not threading.current_thread():
            thread.join()
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise TpiError("plots need matplotlib: pip install matplotlib") from None
    return plt


def _save(fig, path: Path) -> None:
    """PNG at 110 dpi; the figures lay themselves out (no tight-bbox pass: one draw, not two),
    and zlib level 1 (the figures are flat colour, level 6 shrinks them by 5 % at twice the
    time)."""
    with atomic_path(path, overwrite=True) as tmp:
        fig.savefig(tmp, format="png", dpi=110, pil_kwargs={"compress_level": 1})


def heatmap_figure(summary: Summary, metric: str, *, method: str = "tpi", space: str = "left",
                   basis: str = "time"):  # fmt: skip
    """The matplotlib figure of one of Tables II–IV: rows output, columns input experiment.

    The colour bar names the metric and its unit; each cell prints its value with the metric's
    fixed decimals, in black or white by the cell's luminance; a cell without a value is
    hatched grey and marked "no data".
    """
    from matplotlib.patches import Rectangle

    plt = _pyplot()
    exps, grid, cmap, low, high = _heatmap_values(summary, metric, method, space, basis)
    fig, ax = plt.subplots(figsize=(4.8, 4.0))
    fig.subplots_adjust(left=0.15, right=0.85, bottom=0.12, top=0.87)
    image = ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, vmin=low, vmax=high)
    for (o, i), v in np.ndenumerate(grid):
        if np.isfinite(v):
            ax.text(i, o, fixed(v, metric), ha="center", va="center", fontsize=7,
                    color=_text_colour(cmap, v, low, high))  # fmt: skip
        else:
            ax.add_patch(Rectangle((i - 0.5, o - 0.5), 1, 1, facecolor="0.85", hatch="///",
                                   edgecolor="0.6", linewidth=0))  # fmt: skip
            ax.text(i, o, "no data", ha="center", va="center", fontsize=6, color="0.25")
    ticks = [f"Exp {e}" for e in exps]
    ax.set_xticks(range(len(exps)), ticks, fontsize=8)
    ax.set_yticks(range(len(exps)), ticks, fontsize=8)
    ax.set_xlabel("input experiment (template)")
    ax.set_ylabel("output experiment (task)")
    bar = fig.colorbar(image, ax=ax, shrink=0.8)
    _label_heatmap(ax, bar, metric, method, space, basis)
    return fig


def _heatmap_values(summary: Summary, metric: str, method: str, space: str, basis: str):
    """(experiments, grid (out, in) with NaN for no value, colour map, low, high) of a heatmap."""
    plt = _pyplot()
    exps = list(summary.experiments)
    values = summary.matrix.get(method, {}).get(metric_key(metric, basis, space), {})
    grid = np.array(
        [[np.nan if values.get((o, i)) is None else values[(o, i)] for i in exps] for o in exps]
    )
    cmap = plt.get_cmap("viridis" if metric == "r2" else "magma_r")
    finite = grid[np.isfinite(grid)]
    low, high = (0.0, 1.0) if metric == "r2" else (
        (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    )  # fmt: skip
    return exps, grid, cmap, low, high if high > low else low + 1.0


def _text_colour(cmap, value: float, low: float, high: float) -> str:
    """Black on a light cell, white on a dark one (by the cell colour's luminance)."""
    r, g, b, _ = cmap((value - low) / (high - low))
    return "black" if 0.2126 * r + 0.7152 * g + 0.0722 * b > 0.5 else "white"


def _label_heatmap(ax, bar, metric: str, method: str, space: str, basis: str) -> None:
    """A heatmap's title, colour-bar label and colour-bar ticks (plain numbers)."""
    where = f"{SPACE_WORDS.get(space, space)}, {basis} basis, {method}"
    ax.set_title(f"{TITLES[metric]}\n{where}", fontsize=9)
    u = unit(metric, space)
    bar.set_label(f"{METRIC_NAMES[metric]} ({u})" if u else f"{METRIC_NAMES[metric]} (no unit)")
    bar.formatter = _plain_formatter()
    bar.update_ticks()


def _refill_heatmap(fig, summary: Summary, metric: str, method: str, space: str,
                    basis: str) -> bool:  # fmt: skip
    """Turn a ``heatmap_figure`` of a grid without gaps into another such heatmap in place
    (image, colours, cell texts, title, colour bar): the PNG of a new figure's bytes without
    building one. False (and ``fig`` unchanged) when either grid has a gap or they differ in
    size."""
    exps, grid, cmap, low, high = _heatmap_values(summary, metric, method, space, basis)
    ax = fig.axes[0]
    shown = [t.get_text() for t in ax.get_xticklabels()]
    if not np.isfinite(grid).all() or ax.patches or shown != [f"Exp {e}" for e in exps]:
        return False
    image = ax.images[0]
    image.set_data(np.ma.masked_invalid(grid))
    image.set_cmap(cmap)
    image.set_clim(low, high)
    for text, v in zip(ax.texts, grid.ravel(), strict=True):  # made in the grid's order
        text.set_text(fixed(v, metric))
        text.set_color(_text_colour(cmap, v, low, high))
    image.colorbar.update_normal(image)
    _label_heatmap(ax, image.colorbar, metric, method, space, basis)
    return True


def _plain_formatter():
    """Tick labels without scientific notation or offset (``1830``, not ``1.83e+03``)."""
    from matplotlib.ticker import ScalarFormatter

    formatter = ScalarFormatter(useOffset=False)
    formatter.set_scientific(False)
    return formatter


def heatmaps(
    summary: Summary,
    out_dir: Path,
    *,
    method: str = "tpi",
    space: str = "left",
    basis: str = "time",
) -> list[Path]:
    """``heatmap_<metric>_<space>_<basis>.png`` for APD, MSD and R² (see ``heatmap_figure``)."""
    return [heatmap(summary, out_dir, m, method=method, space=space, basis=basis) for m in METRICS]


def heatmap(summary: Summary, out_dir: Path, metric: str, *, method: str = "tpi",
            space: str = "left", basis: str = "time", reuse: bool = False) -> Path:  # fmt: skip
    """``heatmap_<metric>_<space>_<basis>.png`` (see ``heatmap_figure``). ``reuse``: keep the
    figure in this process and refill it for the next heatmap when both grids have no gaps
    (the same PNG bytes; ~25 % less drawing time), e.g. in a pool of figure workers. The figure
    is this thread's (``forget_kept`` drops it)."""
    plt = _pyplot()
    path = out_dir / f"heatmap_{metric}_{space}_{basis}.png"
    kept = getattr(_kept, "heatmap", None) if reuse else None
    if kept is not None and _refill_heatmap(kept, summary, metric, method, space, basis):
        _save(kept, path)
        return path
    fig = heatmap_figure(summary, metric, method=method, space=space, basis=basis)
    _save(fig, path)
    if reuse and not fig.axes[0].patches:
        if kept is not None:
            plt.close(kept)
        _kept.heatmap = fig
    else:
        plt.close(fig)
    return path


def forget_kept() -> None:
    """Close and drop this thread's figure kept by ``heatmap(reuse=True)``, if any."""
    kept = getattr(_kept, "heatmap", None)
    if kept is not None:
        _pyplot().close(kept)
        _kept.heatmap = None


def load_matplotlib() -> None:
    """Import matplotlib (Agg) now, e.g. before forking processes that will draw."""
    _pyplot()


def warm_up() -> None:
    """``load_matplotlib`` and draw a tiny figure with text, an image and a colour bar (not
    saved), so that the fonts and glyph caches a first figure loads are loaded in this process
    and in the processes forked from it: a first heatmap or Fig. 3 took ~0.4 s more than the
    next."""
    import io

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(1.0, 1.0))
    image = ax.imshow(np.eye(2))
    ax.text(0, 0, "0.1", fontsize=7)
    ax.set_title("a\nb", fontsize=9)
    ax.set_xlabel("x", fontsize=8)
    fig.colorbar(image, ax=ax).set_label("c")
    fig.savefig(io.BytesIO(), format="png", dpi=20)
    plt.close(fig)


def warm_up_aside(*, property_docs: bool = True) -> None:
    """``warm_up`` in a thread of this process at a low priority (nice 5: on Linux a thread's
    own), returning at once; the figure functions wait for it. For figure workers started while
    the study starts: their warm-up takes an idle core's time, not the study's. Without
    ``property_docs`` matplotlib is imported without its artists' property lists in their
    docstrings (``_without_property_docs``; a process that only draws)."""

    def run() -> None:
        with contextlib.suppress(OSError, AttributeError):
            os.nice(5)
        if not property_docs:
            _without_property_docs()
        warm_up()

    thread = threading.Thread(target=run, name="tpi_logs.plots.warm_up", daemon=True)
    _warming.append(thread)
    thread.start()


def figure_worker() -> None:
    """The setup of a figure pool's worker, a process that only draws: ``warm_up_aside``
    without the property docstrings."""
    warm_up_aside(property_docs=False)


def _without_property_docs() -> None:
    """Before matplotlib's artists are imported: their docstrings' property lists left empty.

    Importing an ``Artist`` subclass builds its ``set()`` docstring, and every
    ``%(Line2D:kwdoc)s``-style substitution, by inspecting every property setter
    (``matplotlib.artist.kwdoc``): a quarter of ``warm_up``'s CPU in a fresh process (0.66 s with
    it, 0.51 s without, load 6). Only docstrings use it (what ``help()`` shows), never a drawing:
    a process that only draws skips it. Nothing when matplotlib's artists are imported already
    (their docstrings are built then) or matplotlib is missing (the figures say so)."""
    import sys

    if "matplotlib.artist" in sys.modules:
        return
    try:
        from matplotlib import artist
    except ImportError:
        return
    if callable(getattr(artist, "kwdoc", None)):
        artist.kwdoc = lambda *_args, **_kwargs: ""  # any signature a later matplotlib calls


def figure3_file(
    human: Sequence[tuple[int, np.ndarray]],
    plans: Path,
    path: Path,
    *,
    image_size: tuple[int, int] = (320, 240),
) -> Path:
    """``figure3`` of the plans stored in ``plans`` (a study's ``plans.npz``)."""
    return figure3(human, iter_plans(plans), path, image_size=image_size)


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
    plt = _pyplot()
    fig = paths_figure(human, generated, experiments=experiments, image_size=image_size)
    _save(fig, path)
    plt.close(fig)
    return path


def paths_figure(
    human: Iterable[tuple[int, np.ndarray]],
    generated: Iterable[tuple[int, int, np.ndarray]],
    *,
    experiments: Sequence[int] = (1, 2, 3, 4, 5),
    image_size: tuple[int, int] = (320, 240),
):
    """The figure of ``figure3``: one panel per experiment, axes in px, one legend below."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    plt = _pyplot()
    hull_points: dict[int, list[np.ndarray]] = {e: [] for e in experiments}
    for exp, points in human:
        if exp in hull_points:
            hull_points[exp].append(np.asarray(points, float))
    made: dict[int, list[np.ndarray]] = {e: [] for e in experiments}
    for _, out, points in generated:
        if out in made:
            made[out].append(np.asarray(points, float))
    fig, axes = plt.subplots(1, len(experiments), figsize=(3.2 * len(experiments), 3.3),
                             squeeze=False)  # fmt: skip
    for index, (ax, exp) in enumerate(zip(axes[0], experiments, strict=True)):
        if made[exp]:
            pts = np.concatenate(made[exp])
            pts = pts[np.isfinite(pts).all(1)]
            step = max(1, len(pts) // FIG3_POINTS)
            ax.scatter(pts[::step, 0], pts[::step, 1], s=1, c="red", alpha=0.4)
        if hull_points[exp]:
            pts = np.concatenate(hull_points[exp])
            pts = pts[np.isfinite(pts).all(1)]
            ring = convex_hull(pts)
            if len(ring) >= 3:
                ring = np.vstack([ring, ring[:1]])
                ax.fill(ring[:, 0], ring[:, 1], color="tab:blue", alpha=0.25)
                ax.plot(ring[:, 0], ring[:, 1], color="tab:blue", lw=1)
            else:  # on one line: no polygon
                ax.plot(pts[:, 0], pts[:, 1], color="tab:blue", lw=1)
        if not made[exp] and not hull_points[exp]:
            ax.text(image_size[0] / 2, image_size[1] / 2, "no data", ha="center", va="center",
                    color="0.4")  # fmt: skip
        ax.set_title(f"Exp {exp} (output)", fontsize=9)
        ax.set_xlim(0, image_size[0])
        ax.set_ylim(image_size[1], 0)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (px, left camera)", fontsize=8)
        if index == 0:
            ax.set_ylabel("y (px, left camera)", fontsize=8)
    handles = [
        Patch(facecolor="tab:blue", alpha=0.4, edgecolor="tab:blue",
              label="human demonstrations: bounding polygon (convex hull)"),
        Line2D([], [], marker="o", linestyle="", color="red", markersize=4,
               label="generated paths (every input experiment)"),
    ]  # fmt: skip
    fig.legend(handles=handles, loc="lower center", ncol=2, fontsize=8, frameon=False)
    fig.suptitle("Fig. 3 (as in the paper): human bounding polygon and generated hand paths")
    fig.subplots_adjust(left=0.05, right=0.98, bottom=0.25, top=0.82, wspace=0.3)
    return fig


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The corners (k, 2) of the convex hull of ``points`` (n, 2), counter-clockwise from the
    lowest x (then y), collinear points left out (Andrew's monotone chain); fewer than 3 when
    the points lie on one line. The same polygon as ``scipy.spatial.ConvexHull``'s vertices,
    without importing ``scipy.spatial`` (~0.5 s) for one figure."""
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)  # sorted by x, y
    if len(pts) < 3:
        return pts
    # points strictly inside the polygon of the extremes (in x, y, x + y, x - y) are no corners
    x, y = pts[:, 0], pts[:, 1]
    extremes = np.unique([f(v) for v in (x, y, x + y, x - y) for f in (np.argmin, np.argmax)])
    ring = pts[extremes]
    ring = ring[np.argsort(np.arctan2(*(ring - ring.mean(0)).T[::-1]))]  # counter-clockwise
    if len(ring) >= 3:
        edges = np.roll(ring, -1, axis=0) - ring
        to = pts[:, None, :] - ring[None]
        inside = (edges[None, :, 0] * to[..., 1] - edges[None, :, 1] * to[..., 0] > 0).all(1)
        pts = pts[~inside]

    def chain(ordered: np.ndarray) -> list[np.ndarray]:
        kept: list[np.ndarray] = []
        for p in ordered:
            while len(kept) >= 2:
                (ax, ay), (bx, by) = kept[-2], kept[-1]
                if (bx - ax) * (p[1] - ay) - (by - ay) * (p[0] - ax) > 0:  # a left turn
                    break
                kept.pop()
            kept.append(p)
        return kept

    lower, upper = chain(pts), chain(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])
