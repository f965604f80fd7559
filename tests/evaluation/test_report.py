"""The report and the plots, checked on their content: what a reader of the paper looks for."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from tpi_logs.choices import BASES, METRIC_SPACES, METRICS
from tpi_logs.evaluation.document import html, markdown, slug, write_documents
from tpi_logs.evaluation.plots import convex_hull, heatmap, heatmap_figure, paths_figure
from tpi_logs.evaluation.report import summarise
from tpi_logs.metrics import metric_key

VALUES = {"apd": 1834.56789, "msd": 123456.789, "r2": 0.87654321}
"""Values that a %g format would print as 1.83e+03 or round away."""


def _cells(experiments=(1, 2), dmp: bool = True) -> list[dict]:  # type: ignore[no-untyped-def]
    """Two subjects per experiment, every template to every task; one failure, one blind task."""
    cells = []
    names = [(e, s) for e in experiments for s in (1, 2)]
    for te, ts in names:
        for ke, ks in names:
            for method in ("tpi", "dmp") if dmp else ("tpi",):
                cell = {
                    "template": f"e{te}s{ts}", "template_experiment": te, "template_subject": ts,
                    "task": f"e{ke}s{ks}", "task_experiment": ke, "task_subject": ks,
                    "method": method, "status": "ok", "problem": "", "score": 0.5,
                }  # fmt: skip
                for m, b, s in ((m, b, s) for m in METRICS for b in BASES for s in METRIC_SPACES):
                    cell[metric_key(m, b, s)] = VALUES[m] * (1 + 0.1 * te + 0.01 * ke)
                cells.append(cell)
    cells[0] |= {"status": "failed", "problem": "no features matched"}  # tpi e1s1 → e1s1
    return [c for c in cells if not (c["template_experiment"] == 2 and c["task_experiment"] == 1)]


def _numbers(text: str) -> list[str]:
    return re.findall(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[+-]?\d+)?", text)


@pytest.fixture
def report(tmp_path: Path) -> tuple[str, list[Path]]:
    figures = [tmp_path / "heatmap_apd_left_time.png", tmp_path / "fig3_paths.png"]
    text = markdown(summarise(_cells()), figures=figures, notes=["only a test"])
    return text, figures


def test_summary_contents_and_definitions(report: tuple[str, list[Path]]) -> None:
    text, _ = report
    headings = re.findall(r"^## (.+)$", text, re.M)
    assert headings[:3] == ["Contents", "Summary", "How to read this report"]
    for heading in headings[1:]:  # every section is in the contents, with a working anchor
        assert f"- [{heading}](#{slug(heading)})" in text
    summary = text.split("## Summary")[1].split("\n## ")[0]
    assert "4 templates × 4 tasks = 12 single-template plans" in summary  # 2 → 1 left out
    assert "11 of 12 (91.7%)" in summary and "1 failed" in summary
    assert "**Baseline**: movement_primitives DMP, 12 cells" in summary
    assert "**Fusion**: not run (`tpi-logs evaluate --fuse K`" in summary
    assert "only a test" in summary
    for eq in ("(eq. 12)", "(eq. 13)", "(eq. 14)"):
        assert eq in text
    assert "**–** in a table:" in text  # the dash is explained


def test_tables_put_ours_beside_the_papers_with_fixed_decimals(
    report: tuple[str, list[Path]],
) -> None:
    text, _ = report
    assert not re.search(r"\de[+-]\d", text), "no number in exponent notation"
    for name in ("Table I, APD", "Table I, MSD", "Table I, R²"):
        header = text.split(f"### {name}\n\n")[1].splitlines()[0]
        assert "ours left" in header and "paper (iCub" in header and "DMP left" in header
    for name in ("Table II, mean APD (px)", "Table III, mean MSD (px²)", "Table IV, mean R²"):
        table = text.split(f"### {name}\n\n")[1].split("\n\n")[0].splitlines()
        assert table[0].count(" ours |") == 2 and table[0].count(" paper |") == 2  # Exp 1, 2
        assert len(table) == 2 + 2  # header, rule, one row per output experiment
    # every number in a metric's tables has that metric's decimals
    for metric, decimals in (("APD", 2), ("MSD", 1), ("R²", 3)):
        table = text.split(f"### Table I, {metric}\n\n")[1].split("\n\n")[0]
        cells = [c.strip() for row in table.splitlines()[2:] for c in row.split("|")[2:-1]]
        assert cells and all(re.fullmatch(rf"\d+\.\d{{{decimals}}}", c) for c in cells), cells
    assert "| Exp 1 | 2036.37 |" in text.split("### Table I, APD")[1]  # 1834.568 × 1.11, rounded
    # one table per metric, not one per camera and basis
    assert len(re.findall(r"^### Table II,", text, re.M)) == 1 and text.count("### Table I,") == 3


def test_missing_values_are_dashes_and_figures_are_linked(
    report: tuple[str, list[Path]], tmp_path: Path
) -> None:
    text, figures = report
    table = text.split("### Table II, mean APD (px)\n\n")[1].split("\n\n")[0]
    assert "| Exp 1 | 2036.37 | 4.00 | – | 3.40 |" in table  # no cell from experiment 2 to 1
    for figure in figures:
        assert f"]({figure.name})" in text and "![" in text
    assert "Table II heatmap: APD, left camera, time basis" in text
    # the HTML: the same sections, tables and the figures inline
    page = html(text)
    assert page.count("<table>") == len(re.findall(r"^\|---", text, re.M)) > 10
    for figure in figures:
        assert f'src="{figure.name}"' in page
    assert 'id="summary"' in page and 'href="#summary"' in page
    written = write_documents(summarise(_cells()), tmp_path, figures=figures)
    assert [p.name for p in written] == ["report.md", "report.html"]
    assert written[1].read_text(encoding="utf-8").startswith("<!doctype html>")


def test_fused_rows_are_named_in_words() -> None:
    cells = _cells(dmp=False)
    for cell in [c for c in cells if c["template"] != c["task"]][:3]:
        cells.append(cell | {"method": "fused"})
    text = markdown(summarise(cells))
    fused = text.split("## Fused vs single-template plans")[1]
    assert "MSD over time, left camera (px²)" in fused and "msd_time_left" not in fused
    assert "**Baseline**: not run" in text


def test_heatmap_units_contrast_and_missing_cells() -> None:
    summary = summarise(_cells())
    for metric, label in (("apd", "APD (px)"), ("msd", "MSD (px²)"), ("r2", "R² (no unit)")):
        fig = heatmap_figure(summary, metric)
        ax, bar = fig.axes
        assert bar.get_ylabel() == label
        assert ax.get_xlabel() == "input experiment (template)"
        assert ax.get_ylabel() == "output experiment (task)"
        texts = [t for t in ax.texts]
        assert "no data" in [t.get_text() for t in texts]  # out 1 ← in 2 has no cell
        shown = [t.get_text() for t in texts if t.get_text() != "no data"]
        assert all("e+" not in t for t in shown) and len(shown) == 3
        fig.canvas.draw()
        ticks = [t.get_text() for t in bar.get_yticklabels()]
        assert ticks and all("e+" not in t and "×10" not in t for t in ticks), ticks
        image = ax.images[0]
        for t in texts:
            if t.get_text() == "no data":
                continue
            x, y = t.get_position()
            r, g, b, _ = image.cmap(image.norm(image.get_array()[int(y), int(x)]))
            light = 0.2126 * r + 0.7152 * g + 0.0722 * b > 0.5
            assert t.get_color() == ("black" if light else "white")


def test_a_one_template_study_draws_its_single_cell_and_path() -> None:
    """The figures of ``evaluate`` on a one-template store: each heatmap is a 1 x 1 grid of the
    self-mapping's value, coloured in a range widened from the single value (no division by a
    zero range), and Fig. 3 one panel of one human path and one generated path."""
    import matplotlib.pyplot as plt

    from tpi_logs.labels import fixed

    cells = [c for c in _cells((1,), dmp=False) if c["template"] == c["task"] == "e1s2"]
    summary = summarise(cells)
    for metric, space, basis in (
        ("apd", "left", "time"),
        ("msd", "3d", "arc"),
        ("r2", "left", "arc"),
    ):
        fig = heatmap_figure(summary, metric, space=space, basis=basis)
        ax = fig.axes[0]
        want = cells[0][metric_key(metric, basis, space)]
        assert [t.get_text() for t in ax.texts] == [fixed(want, metric)]
        low, high = ax.images[0].get_clim()
        assert low <= want <= high and high > low
        fig.canvas.draw()
        plt.close(fig)
    hand = np.c_[np.linspace(50, 200, 30), np.linspace(100, 150, 30)]
    fig = paths_figure([(1, hand)], [(1, 1, hand + 2)], experiments=(1,))
    assert len(fig.axes) == 1 and "no data" not in [t.get_text() for t in fig.axes[0].texts]
    fig.canvas.draw()
    plt.close(fig)


def test_a_study_without_human_paths_draws_no_data_cells_and_the_plans_alone() -> None:
    """The figures of ``evaluate --tasks`` on task logs without a human path: every heatmap
    cell "no data" (no value to take a colour range from), and Fig. 3 the generated paths
    without a bounding polygon."""
    import matplotlib.pyplot as plt

    from tpi_logs.evaluation.cells import METRIC_KEYS, NO_HUMAN

    cells = [c | {k: None for k in METRIC_KEYS} | {"status": NO_HUMAN}
             for c in _cells((5,), dmp=False)]  # fmt: skip
    summary = summarise(cells)
    for metric in METRICS:
        fig = heatmap_figure(summary, metric)
        ax = fig.axes[0]
        assert [t.get_text() for t in ax.texts] == ["no data"] and len(ax.patches) == 1
        fig.canvas.draw()
        plt.close(fig)
    plan = np.c_[np.linspace(50, 200, 30), np.linspace(100, 150, 30)]
    fig = paths_figure([], [(5, 5, plan), (5, 5, plan + 3)], experiments=(5,))
    ax = fig.axes[0]
    assert len(ax.collections) == 1 and not ax.patches and not ax.lines  # red points only
    assert "no data" not in [t.get_text() for t in ax.texts]
    fig.canvas.draw()
    plt.close(fig)


def test_fig3_axes_and_one_shared_legend() -> None:
    hand = np.c_[np.linspace(50, 200, 30), np.linspace(100, 150, 30)]
    fig = paths_figure([(1, hand), (1, hand + 5), (2, hand)], [(1, 1, hand + 2), (1, 2, hand)],
                       experiments=(1, 2, 3))  # fmt: skip
    axes = fig.axes
    assert [ax.get_xlabel() for ax in axes] == ["x (px, left camera)"] * 3
    assert axes[0].get_ylabel() == "y (px, left camera)"
    assert all(ax.get_legend() is None for ax in axes) and len(fig.legends) == 1
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == [
        "human demonstrations: bounding polygon (convex hull)",
        "generated paths (every input experiment)",
    ]
    assert "no data" in [t.get_text() for t in axes[2].texts]


def test_convex_hull_is_scipys() -> None:
    """Fig. 3's hull against ``scipy.spatial.ConvexHull`` (the oracle): the same corners, in
    counter-clockwise order, for scattered, pixel-rounded (many duplicates and collinear points)
    and degenerate point sets."""
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(4)
    for n in (3, 4, 7, 60, 1500):
        for points in (rng.normal(100, 40, (n, 2)), np.round(rng.uniform(0, 40, (n, 2)) / 8)):
            ring = convex_hull(points)
            hull = ConvexHull(points)
            assert {tuple(p) for p in ring} == {tuple(p) for p in points[hull.vertices]}
            a, b = np.roll(ring, -1, 0) - ring, np.roll(ring, -2, 0) - ring
            turns = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
            assert (turns > 0).all()  # convex and counter-clockwise, no collinear corner
    line = np.c_[np.arange(5.0), 2 * np.arange(5.0)]
    assert convex_hull(line).tolist() == [[0.0, 0.0], [4.0, 8.0]]
    assert len(convex_hull(np.ones((4, 2)))) == 1


def test_reused_heatmap_figure_writes_a_new_figures_bytes(tmp_path: Path) -> None:
    """``heatmap(reuse=True)`` refills one figure for heatmaps without gaps: every PNG must be
    the bytes a new figure writes; a heatmap with a gap ("no data") is drawn anew, and the
    figure kept after it still refills correctly."""
    from tpi_logs.evaluation import plots

    gappy = _cells((1, 2, 3))  # 2 → 1 left out: a gap
    full = [c | {"status": "ok", "problem": ""} for c in gappy]
    full += [c | {"template_experiment": 2, "template": "e2" + c["template"][2:]}
             for c in full if c["template_experiment"] == c["task_experiment"] == 1]  # fmt: skip
    for n, cell in enumerate(full):  # values that differ from cell to cell and key to key
        for key in [k for k in cell if k.startswith(("apd", "msd", "r2"))]:
            cell[key] *= 1 + 0.03 * ((n * 7 + len(key)) % 11)
    # every metric, space and basis, each of them changing between consecutive refills
    combos = [("apd", "left", "time"), ("msd", "3d", "arc"), ("r2", "left", "arc"),
              ("msd", "left", "time"), ("r2", "3d", "time"), ("apd", "3d", "arc")]  # fmt: skip
    assert {c[0] for c in combos} == set(METRICS) and {c[2] for c in combos} == set(BASES)
    order = [(full, m, s, b) for m, s, b in combos]
    order.insert(4, (gappy, "apd", "left", "arc"))
    kept = []
    for cells, metric, space, basis in order:
        summary = summarise(cells)
        fresh_dir, reused_dir = tmp_path / "fresh", tmp_path / "reused"
        fresh_dir.mkdir(exist_ok=True)
        reused_dir.mkdir(exist_ok=True)
        a = heatmap(summary, fresh_dir, metric, space=space, basis=basis)
        b = heatmap(summary, reused_dir, metric, space=space, basis=basis, reuse=True)
        assert a.read_bytes() == b.read_bytes(), (metric, space, basis, cells is gappy)
        kept.append(plots._kept.heatmap)
    assert kept[4] is kept[3] and len({id(f) for f in kept}) == 1  # refilled, gap drawn anew


DRAW_IN_A_FIGURE_WORKER = """
import pickle, sys
from pathlib import Path
from tpi_logs.evaluation import plots
plots.figure_worker()
summary, out = pickle.loads(Path(sys.argv[1]).read_bytes())
plots.heatmap(summary, out, "msd", space="3d", basis="arc")  # after the warm-up (it waits)
import matplotlib.lines
print(len(matplotlib.lines.Line2D.set.__doc__))
"""


def test_a_figure_worker_draws_the_same_bytes_without_property_docstrings(tmp_path: Path) -> None:
    """``plots.figure_worker`` (a figure pool worker's setup) imports matplotlib without its
    artists' property docstrings: in a fresh process, as the pool's workers start, the
    docstrings are empty and the PNG (image, texts, colour bar, a hatched gap) is the bytes
    drawn here, docstrings built."""
    import pickle
    import subprocess
    import sys

    import matplotlib.lines

    summary = summarise(_cells((1, 2, 3)))
    (tmp_path / "there").mkdir()
    args = tmp_path / "args.pickle"
    args.write_bytes(pickle.dumps((summary, tmp_path / "there")))
    ran = subprocess.run([sys.executable, "-c", DRAW_IN_A_FIGURE_WORKER, str(args)],
                         capture_output=True, text=True)  # fmt: skip
    assert ran.returncode == 0, ran.stderr
    assert int(ran.stdout) < len(matplotlib.lines.Line2D.set.__doc__) / 4  # the list left out
    here = heatmap(summary, tmp_path, "msd", space="3d", basis="arc")
    assert heatmap_figure(summary, "msd", space="3d", basis="arc").axes[0].patches  # a gap
    assert here.read_bytes() == (tmp_path / "there" / here.name).read_bytes()
