"""The cross-validation report as a document to read beside the paper: markdown and HTML.

``markdown`` writes: a summary (N×M, planned share, baseline, fusion), contents, the metric
definitions (eqs 12–14), the figures, Table I and Tables II–IV with our numbers and the paper's
side by side (one table per metric, left camera, time basis, as the paper), the other spaces
and bases in one compact table per metric, the R² > 0.7 share, waypoints, fusion and failures.
Numbers have fixed decimals per metric (``units.DECIMALS``); ``–`` marks a missing value.
``html`` renders that markdown (the subset written here) with the figures inline.
"""

from __future__ import annotations

import html as html_escape
import re
from collections.abc import Sequence
from pathlib import Path

from tpi_logs.choices import BASES, METRICS
from tpi_logs.choices import METRIC_SPACES as SPACES
from tpi_logs.evaluation.report import (
    EXPERIMENTS,
    METHOD_WORDS,
    PAPER,
    R2_GOOD,
    Summary,
    planned_share,
)
from tpi_logs.labels import (
    METRIC_NAMES,
    METRIC_WORDS,
    SPACE_WORDS,
    fixed,
    key_label,
    unit,
)
from tpi_logs.metrics import metric_key

MISSING = "–"
DEFINITIONS = [
    "**APD** (eq. 12), "
    + METRIC_WORDS["apd"]
    + ": APD = | Σᵢ ‖m′ᵢ₊₁ − m′ᵢ‖ − Σᵢ ‖mᵢ₊₁ − mᵢ‖ |, in px (cameras) or mm (3-D). 0 is best.",
    "**MSD** (eq. 13), "
    + METRIC_WORDS["msd"]
    + ": MSD = (1/N) Σᵢ ‖m′ᵢ − mᵢ‖², in px² or mm². 0 is best.",
    "**R²** (eq. 14), "
    + METRIC_WORDS["r2"]
    + ": R² = Σᵢ (mᵢ − m̄)·(m′ᵢ − m̄′) / √(Σᵢ ‖mᵢ − m̄‖² · Σᵢ ‖m′ᵢ − m̄′‖²), no unit, "
    f"−1…1. 1 is best; the paper calls R² > {R2_GOOD} close enough to the human path.",
    "m′ is the planned hand path, m the human one, both resampled by cubic spline to the same "
    "N points: over **time** (as the paper: the shorter is lengthened, so a different speed "
    "counts as error) or over **arc length** (uniform in length: shape only).",
    "Spaces: **left**/**right** camera in undistorted pixels; **3-D** the two camera plans "
    "triangulated, in millimetres. The paper's numbers are the iCub's image-space results "
    "(time basis), printed beside ours for reference.",
    f"**{MISSING}** in a table: no cell had a value there — the experiment pair is not in "
    "this study, no plan was made (see the failures at the end), or the task has no human path "
    "to compare with.",
    "Decimals are fixed per metric: APD 2, MSD 1, R² 3.",
]


def slug(title: str) -> str:
    """The anchor of a heading, as GitHub makes it (lowercase, punctuation dropped, ``-``)."""
    text = re.sub(r"[^\w\- ]", "", title.strip().lower())
    return text.replace(" ", "-")


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return [*lines, *("| " + " | ".join(r) + " |" for r in rows), ""]


def _share(value: float | None) -> str:
    return MISSING if value is None else f"{100 * value:.1f}%"


def _mean(values: Sequence[float | None]) -> float | None:
    finite = [v for v in values if v is not None]
    return sum(finite) / len(finite) if finite else None


def markdown(
    summary: Summary,
    *,
    figures: Sequence[Path] = (),
    notes: Sequence[str] = (),
    title: str = "tpi-logs cross-validation report",
) -> str:
    """The report (see the module docstring); ``figures`` are linked by file name."""
    exps = [e for e in summary.experiments if e in EXPERIMENTS] or list(EXPERIMENTS)
    sections = [
        ("Summary", _summary(summary, notes)),
        ("How to read this report", [*(f"- {d}" for d in DEFINITIONS), ""]),
        ("Figures", _figures(figures)),
        ("Table I: self-mapping, ours beside the paper", _table1(summary, exps)),
        ("Tables II–IV: input → output experiment, ours beside the paper", _matrix(summary, exps)),
        ("Other spaces and bases", _others(summary)),
        (f"Share of cases with R² > {R2_GOOD}", _good(summary)),
        ("Planned share and what the plans rest on", _evidence(summary)),
        ("Waypoint hit rate", _waypoints(summary)),
        ("Fused vs single-template plans", _fusion(summary)),
        ("Cells that could not be planned", _problems(summary)),
    ]
    sections = [(name, body) for name, body in sections if body]
    lines = [f"# {title}", "", "## Contents", ""]
    lines += [f"- [{name}](#{slug(name)})" for name, _ in sections]
    lines.append("")
    for name, body in sections:
        lines += [f"## {name}", "", *body]
    return "\n".join(lines).rstrip("\n") + "\n"


def _summary(summary: Summary, notes: Sequence[str]) -> list[str]:
    tpi = summary.cells.get("tpi", {})
    total = sum(tpi.values())
    ok = tpi.get("ok", 0)
    lines = [
        f"- **Study**: {summary.templates} templates × {summary.tasks} tasks = {total} "
        "single-template plans (template i → task j), experiments "
        + ", ".join(str(e) for e in summary.experiments)
        + ".",
        f"- **Planned**: {_share(planned_share(summary, 'tpi'))} of the cells; **measured** "
        f"against a human path: {ok} of {total} ({_share(ok / total if total else None)})"
        + "".join(
            f"; {n} {status.replace('_', ' ')}"
            for status, n in sorted(tpi.items())
            if status != "ok"
        )
        + ".",
    ]
    own = summary.self_mapping.get("tpi", {}).get(metric_key("r2", "time", "left"), {})
    good = summary.good_share.get("tpi", {}).get("left", {}).get("time")
    lines.append(
        f"- **Result** (left camera, time basis, as the paper): R² > {R2_GOOD} in {_share(good)} "
        f"of the cells (paper: {100 * PAPER.share_r2_good:.0f}%); mean self-mapping R² "
        f"{fixed(_mean(list(own.values())), 'r2')} (paper: "
        f"{fixed(sum(PAPER.table1['r2']) / 5, 'r2')})."
    )
    dmp = summary.cells.get("dmp")
    lines.append(
        f"- **Baseline**: movement_primitives DMP, {sum(dmp.values())} cells "
        f"({dmp.get('ok', 0)} measured); in Table I and the last tables."
        if dmp
        else "- **Baseline**: not run (`tpi-logs evaluate` runs it when movement_primitives is "
        "installed: `pip install 'tpi-logs[bench]'`; `--no-baseline` turns it off)."
    )
    fused = summary.cells.get("fused")
    lines.append(
        f"- **Fusion**: {sum(fused.values())} fused plans ({METHOD_WORDS['fused']}); see "
        "[Fused vs single-template plans](#fused-vs-single-template-plans)."
        if fused
        else "- **Fusion**: not run (`tpi-logs evaluate --fuse K` adds plans fused from the "
        "K best templates)."
    )
    lines += [f"- **Note**: {note}" for note in notes]
    return [*lines, ""]


def _figures(figures: Sequence[Path]) -> list[str]:
    lines = []
    for path in figures:
        name = Path(path).name
        lines += [f"- [{_figure_title(name)}]({name})", "", f"  ![{_figure_title(name)}]({name})"]
        lines.append("")
    return lines


def _figure_title(name: str) -> str:
    """``heatmap_msd_left_time.png`` → ``Table III heatmap: MSD, left camera, time basis``."""
    tables = {"apd": "II", "msd": "III", "r2": "IV"}
    parts = Path(name).stem.split("_")
    if parts[0] == "heatmap" and len(parts) == 4:
        metric, space, basis = parts[1:]
        return (
            f"Table {tables.get(metric, '?')} heatmap: {METRIC_NAMES.get(metric, metric)}, "
            f"{SPACE_WORDS.get(space, space)}, {basis} basis"
        )
    if parts[0] == "fig3":
        return "Fig. 3: human bounding polygon and generated paths, left camera"
    return Path(name).stem


def _table1(summary: Summary, exps: list[int]) -> list[str]:
    """Per metric: rows experiments; ours left, right, 3-D (and DMP left) beside the paper."""
    lines = [
        "Each template planned for its own demonstration's scene (the paper's 75 self-mapping "
        "cases); time basis. Fused plans leave the task's own demonstration out, so they have "
        "no self-mapping.",
        "",
    ]
    methods = [m for m in ("tpi", "dmp") if m in summary.self_mapping]
    for metric in METRICS:
        header = ["experiment"]
        columns = []
        for method in methods:
            who = "ours" if method == "tpi" else "DMP"
            for space in SPACES if method == "tpi" else ("left",):
                u = unit(metric, space)
                header.append(f"{who} {space}" + (f" ({u})" if u else ""))
                columns.append(summary.self_mapping[method].get(metric_key(metric, "time", space)))
        paper_unit = unit(metric, "left")
        header.append(f"paper (iCub, {paper_unit})" if paper_unit else "paper (iCub)")
        rows = []
        for e in exps:
            row = [f"Exp {e}"] + [fixed((c or {}).get(e), metric) for c in columns]
            rows.append([*row, fixed(PAPER.table1[metric][e - 1], metric)])
        lines += [f"### Table I, {METRIC_NAMES[metric]}", "", *_table(header, rows)]
    return lines


def _matrix(summary: Summary, exps: list[int]) -> list[str]:
    """Per metric: rows output experiment; per input experiment, ours then the paper's."""
    cells = summary.matrix.get("tpi", {})
    names = {"apd": "II", "msd": "III", "r2": "IV"}
    lines = [
        "Mean over the single-template plans from templates of the input experiment (columns) "
        "to tasks of the output experiment (rows); left camera, time basis.",
        "",
    ]
    for metric in METRICS:
        values = cells.get(metric_key(metric, "time", "left"), {})
        header = ["out \\ in"]
        for i in exps:
            header += [f"Exp {i} ours", f"Exp {i} paper"]
        rows = []
        for o in exps:
            row = [f"Exp {o}"]
            for i in exps:
                paper = PAPER.matrix[metric][o - 1][i - 1]
                row += [fixed(values.get((o, i)), metric), fixed(paper, metric)]
            rows.append(row)
        u = unit(metric, "left")
        lines += [
            f"### Table {names[metric]}, mean {METRIC_NAMES[metric]}" + (f" ({u})" if u else ""),
            "",
            *_table(header, rows),
        ]
    return lines


def _others(summary: Summary) -> list[str]:
    """Per metric: one row per method, space and basis; self, same-experiment, other means."""
    lines = [
        "The same study in every space and basis, each method: the mean of Table I "
        "(self-mapping), of the diagonal of Tables II–IV (same experiment) and of the rest "
        "(other experiments).",
        "",
    ]
    for metric in METRICS:
        rows = []
        for method, by_key in summary.matrix.items():
            for space in SPACES:
                for basis in BASES:
                    key = metric_key(metric, basis, space)
                    cells = by_key.get(key, {})
                    own = summary.self_mapping.get(method, {}).get(key, {})
                    same = [v for (o, i), v in cells.items() if o == i]
                    other = [v for (o, i), v in cells.items() if o != i]
                    u = unit(metric, space)
                    rows.append([
                        method, SPACE_WORDS[space] + (f" ({u})" if u else ""), basis,
                        fixed(_mean(list(own.values())), metric),
                        fixed(_mean(same), metric), fixed(_mean(other), metric),
                    ])  # fmt: skip
        header = ["method", "space", "basis", "self-mapping", "same experiment", "other exps"]
        lines += [f"### {METRIC_NAMES[metric]}", "", *_table(header, rows)]
    return lines


def _good(summary: Summary) -> list[str]:
    rows = [
        [method, SPACE_WORDS[space], *(_share(by_basis.get(b)) for b in BASES)]
        for method, by_space in summary.good_share.items()
        for space, by_basis in by_space.items()
    ]
    if not rows:
        return []
    return [
        "All measured cells, self-mappings included.",
        "",
        *_table(["method", "space", "time basis", "arc basis"], rows),
        f"Paper (iCub, image space, time basis): {100 * PAPER.share_r2_good:.0f}%.",
        "",
    ]


def _evidence(summary: Summary) -> list[str]:
    """Planned share, what the plans rest on, and the R² > 0.7 share without the fallbacks."""
    rows = []
    for method, counts in summary.evidence.items():
        verified = summary.good_share_verified.get(method, {}).get("left", {})
        good = summary.good_share.get(method, {}).get("left", {})
        rows.append([
            method, _share(planned_share(summary, method)),
            ", ".join(f"{n} {e}" for e, n in sorted(counts.items())),
            *(_share(good.get(b)) for b in BASES), *(_share(verified.get(b)) for b in BASES),
        ])  # fmt: skip
    if not rows:
        return []
    header = ["method", "planned", "cells by evidence"]
    header += [f"R² > {R2_GOOD}, {b} (all)" for b in BASES]
    header += [f"R² > {R2_GOOD}, {b} (verified features only)" for b in BASES]
    return [
        "Where too few verified feature matches are found, the planner still plans: from "
        "relaxed matches (a looser ratio test, still RANSAC-verified), else the scene layout "
        "(each steering role's median feature position paired), else the start pairs alone; "
        "each such cell says so (`evidence`, `confidence` in the cells). Left camera.",
        "",
        *_table(header, rows),
    ]


def _waypoints(summary: Summary) -> list[str]:
    if not summary.waypoint_hits:
        return []
    rows = [
        [m, _share(r), str(summary.waypoint_cases.get(m, 0))]
        for m, r in summary.waypoint_hits.items()
    ]
    return [
        "Experiment-5 tasks: the plan passes within the waypoint's tolerance.",
        "",
        *_table(["method", "hit rate", "cases"], rows),
    ]


def _fusion(summary: Summary) -> list[str]:
    if not summary.fusion:
        return []
    tasks = next(iter(summary.fusion.values()))["tasks"]
    lines = [
        f"Mean over {tasks} tasks, the task's own demonstration left out. *Best single*: the "
        "template selection scores first (what `plan` uses without `--fuse`); *same-experiment "
        "single*: the mean over the task's own experiment's other templates.",
        "",
    ]
    kinds = ("fused", "best_single", "same_experiment_single")
    rows = [
        [key_label(key), *(fixed(means[n], key.split("_")[0]) for n in kinds)]
        for key, means in summary.fusion.items()
    ]
    return [*lines, *_table(["metric", "fused", "best single", "same-experiment single"], rows)]


def _problems(summary: Summary) -> list[str]:
    if not summary.problems:
        return []
    top = sorted(summary.problems.items(), key=lambda kv: -kv[1])[:10]
    return _table(["cells", "problem"], [[str(n), p] for p, n in top])


# -- HTML --------------------------------------------------------------------------------------

_STYLE = (
    "body{font-family:system-ui,sans-serif;max-width:72rem;margin:2rem auto;padding:0 1rem;"
    "line-height:1.45}table{border-collapse:collapse;margin:.5rem 0 1rem}"
    "th,td{border:1px solid #bbb;padding:.2rem .5rem;text-align:right}"
    "th:first-child,td:first-child{text-align:left}th{background:#eee}"
    "img{max-width:100%;border:1px solid #ddd}code{background:#f3f3f3;padding:0 .2rem}"
)


def _inline(text: str) -> str:
    """Escape, then images, links, bold, italics and code of one line of our markdown."""
    out = html_escape.escape(text, quote=False)
    out = re.sub(r"!\[([^\]]*)\]\(([^)]+)\)", r'<img alt="\1" src="\2">', out)
    out = re.sub(r"\[([^\]]+)\]\(([^)]+)\)", r'<a href="\2">\1</a>', out)
    out = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", out)
    out = re.sub(r"(?<![\w*])\*([^*]+)\*(?![\w*])", r"<em>\1</em>", out)
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", out)


def html(markdown_text: str, *, title: str = "tpi-logs cross-validation report") -> str:
    """The report's markdown as one HTML page; figures (``![..](file.png)``) shown inline."""
    body: list[str] = []
    lines = markdown_text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        heading = re.match(r"(#{1,6}) (.*)", line)
        if heading:
            level, text = len(heading.group(1)), heading.group(2)
            body.append(f'<h{level} id="{slug(text)}">{_inline(text)}</h{level}>')
        elif line.startswith("| "):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                rows.append(lines[i])
                i += 1
            cells = [[c.strip() for c in r.strip("|").split(" | ")] for r in rows]
            head, data = cells[0], cells[2:]
            body.append("<table><thead><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in head))
            body.append("</tr></thead><tbody>")
            body += ["<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in data]
            body.append("</tbody></table>")
            continue
        elif line.startswith("- "):
            items = []
            while i < len(lines) and (lines[i].startswith("- ") or lines[i].startswith("  ")):
                if lines[i].startswith("- "):
                    items.append(_inline(lines[i][2:]))
                elif lines[i].strip():
                    items[-1] += "<br>" + _inline(lines[i].strip())
                i += 1
                while (
                    i < len(lines)
                    and not lines[i].strip()
                    and i + 1 < len(lines)
                    and (lines[i + 1].startswith("  "))
                ):
                    i += 1
            body.append("<ul>" + "".join(f"<li>{item}</li>" for item in items) + "</ul>")
            continue
        elif line.strip():
            body.append(f"<p>{_inline(line)}</p>")
        i += 1
    return (
        f'<!doctype html>\n<html lang="en"><head><meta charset="utf-8"><title>'
        f"{html_escape.escape(title)}</title><style>{_STYLE}</style></head><body>\n"
        + "\n".join(body)
        + "\n</body></html>\n"
    )


def write_documents(
    summary: Summary, out_dir: Path, *, figures: Sequence[Path] = (), notes: Sequence[str] = ()
) -> list[Path]:
    """``report.md`` and ``report.html`` (figures inline) in ``out_dir``, written atomically."""
    from tpi_logs.atomic import atomic_path

    text = markdown(summary, figures=figures, notes=notes)
    written = []
    for name, content in (("report.md", text), ("report.html", html(text))):
        with atomic_path(out_dir / name, overwrite=True) as tmp:
            tmp.write_text(content, encoding="utf-8")
        written.append(out_dir / name)
    return written
