"""The cross-validation report: the paper's published tables as data, our grouped tables, outputs.

The study streams one row per (template, task, method) into ``cells.jsonl`` (see ``study``);
everything here is computed from that file in one streaming pass, so memory does not grow with
the N×N matrix. Tables follow the paper's layout: Table I is the self-mapping per experiment,
Tables II–IV the mean APD, MSD and R² from input experiment (columns) to output experiment (rows).
Every metric exists twice: resampled over time, as the paper does, and over arc length.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Iterator
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tpi_logs.atomic import atomic_path
from tpi_logs.choices import BASES, METRIC_SPACES
from tpi_logs.evaluation.cells import COLUMNS, METRIC_KEYS, NO_HUMAN, OK
from tpi_logs.labels import fixed
from tpi_logs.metrics import metric_key

EXPERIMENTS: tuple[int, ...] = (1, 2, 3, 4, 5)
R2_GOOD = 0.7
"""The paper's threshold for a path "close enough" to the human one (VI)."""

BASIS_WORDS = {
    "time": "resampled over time (as the paper; human speed differences count as error)",
    "arc": "resampled over arc length (shape only; timing removed)",
}
SPACE_UNITS = {"left": "px", "right": "px", "3d": "mm"}
METHOD_WORDS = {
    "tpi": "single-template plans (template i → task j)",
    "fused": "fused plans (top-K templates per task, the task's own demonstration left out)",
    "dmp": "baseline: movement_primitives DMP (template imitated, task start and goal)",
}
REPORT_FILES: tuple[str, ...] = (
    "report.md",
    "report.html",
    "summary.json",
    "cells.csv",
    "cells.json",
)
"""What ``write_report`` (data) and ``document.write_documents`` (the report) write."""


@dataclass(frozen=True)
class PaperTables:
    """The published numbers of the paper (section VI, Tables I–IV), iCub data, image pixels.

    ``table1[metric]`` is the self-mapping per experiment 1–5; ``matrix[metric][out][in]`` the
    mean from input experiment ``in`` (column) to output experiment ``out`` (row), 0-based.
    """

    table1: dict[str, tuple[float, ...]]
    matrix: dict[str, tuple[tuple[float, ...], ...]]
    share_r2_good: float


PAPER = PaperTables(
    table1={
        "apd": (2.59, 2.53, 3.46, 4.64, 6.79),
        "msd": (24.6, 10.7, 41.2, 38.6, 27.0),
        "r2": (0.996, 0.999, 0.991, 0.991, 0.994),
    },
    matrix={
        "apd": (
            (4.0, 3.4, 36.9, 188.9, 249.4),
            (4.8, 3.2, 88.2, 111.4, 179.6),
            (13.5, 75.7, 11.0, 19.2, 106.8),
            (46.2, 21.6, 43.6, 9.8, 18.0),
            (36.3, 37.3, 55.8, 22.5, 9.5),
        ),
        "msd": (
            (176, 298, 1222, 7388, 8390),
            (117, 57, 1899, 2809, 5095),
            (799, 2832, 399, 962, 2869),
            (1548, 667, 1164, 203, 343),
            (1139, 834, 1286, 459, 280),
        ),
        "r2": (
            (0.961, 0.953, 0.817, 0.414, 0.380),
            (0.993, 0.995, 0.941, 0.740, 0.711),
            (0.861, 0.444, 0.891, 0.774, 0.747),
            (0.757, 0.817, 0.871, 0.957, 0.938),
            (0.835, 0.816, 0.872, 0.885, 0.962),
        ),
    },
    share_r2_good=0.88,
)


@dataclass
class _Mean:
    """A running mean that ignores missing values."""

    total: float = 0.0
    count: int = 0

    def add(self, value: float | None) -> None:
        if value is not None and math.isfinite(value):
            self.total += value
            self.count += 1

    @property
    def value(self) -> float | None:
        return self.total / self.count if self.count else None


@dataclass
class Summary:
    """Grouped results of one study, per method; ``None`` where no cell had a value.

    ``self_mapping[method][key][exp]``: mean over the cells whose template is the task's own
    demonstration; ``matrix[method][key][(out, in)]``: mean over the cells from experiment ``in``
    to ``out``; ``good_share[method][space][basis]``: share of ok cells with R² > ``R2_GOOD``.
    """

    cells: dict[str, dict[str, int]] = field(default_factory=dict)  # method → status → count
    self_mapping: dict[str, dict[str, dict[int, float | None]]] = field(default_factory=dict)
    matrix: dict[str, dict[str, dict[tuple[int, int], float | None]]] = field(default_factory=dict)
    good_share: dict[str, dict[str, dict[str, float | None]]] = field(default_factory=dict)
    waypoint_hits: dict[str, float | None] = field(default_factory=dict)  # method → rate
    waypoint_cases: dict[str, int] = field(default_factory=dict)
    problems: dict[str, int] = field(default_factory=dict)  # failure message → count
    evidence: dict[str, dict[str, int]] = field(default_factory=dict)  # method → evidence → cells
    good_share_verified: dict[str, dict[str, dict[str, float | None]]] = field(
        default_factory=dict
    )  # as good_share, over the cells resting on verified feature matches only
    experiments: tuple[int, ...] = ()
    fusion: dict[str, dict[str, float | None]] = field(default_factory=dict)  # see _FusionGain
    templates: int = 0  # distinct templates of the single-template plans (N of N×M)
    tasks: int = 0  # distinct tasks (M)

    def to_json(self) -> dict[str, Any]:
        """Plain JSON (string keys, ``null`` for missing)."""
        return {
            "cells": self.cells,
            "templates": self.templates,
            "tasks": self.tasks,
            "experiments": list(self.experiments),
            "self_mapping": self.self_mapping,
            "matrix": {
                method: {
                    k: {f"{o}<-{i}": v for (o, i), v in cells.items()} for k, cells in by.items()
                }
                for method, by in self.matrix.items()
            },
            "share_r2_above_0.7": self.good_share,
            "waypoint_hit_rate": self.waypoint_hits,
            "waypoint_cases": self.waypoint_cases,
            "problems": self.problems,
            "evidence": self.evidence,
            "share_r2_above_0.7_verified_features": self.good_share_verified,
            "fusion_vs_single": self.fusion,
            "paper": {
                "table1": PAPER.table1,
                "matrix": PAPER.matrix,
                "share_r2_above_0.7": PAPER.share_r2_good,
            },
        }


def read_cells(path: Path) -> Iterator[dict[str, Any]]:
    """Stream the cell rows of a ``cells.jsonl`` file."""
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.strip():
                yield json.loads(line)


FUSION_KEYS: tuple[str, ...] = tuple(
    metric_key(m, b, s) for s in ("left", "3d") for m in ("msd", "r2") for b in BASES
)


class _FusionGain:
    """Per task, the fused plan beside the single-template plans of the same task.

    Fused plans leave the task's own demonstration out, so the singles compared are the other
    templates' plans: the one that selection scores best (what ``plan`` would use) and the mean
    of those of the task's own experiment. Memory: one row per task, not per cell.
    """

    def __init__(self) -> None:
        self.fused: dict[str, dict[str, Any]] = {}
        self.best: dict[str, dict[str, Any]] = {}
        self.same: dict[str, dict[str, _Mean]] = {}

    def add(self, cell: dict[str, Any]) -> None:
        task = cell["task"]
        if cell["method"] == "fused":
            self.fused[task] = cell
        elif cell["method"] == "tpi" and cell["template"] != task:
            best = self.best.get(task)
            if best is None or (cell.get("score") or 0.0) > (best.get("score") or 0.0):
                self.best[task] = cell
            if cell["template_experiment"] == cell["task_experiment"]:
                same = self.same.setdefault(task, {k: _Mean() for k in FUSION_KEYS})
                for key in FUSION_KEYS:
                    same[key].add(cell.get(key))

    def means(self) -> dict[str, dict[str, float | None]]:
        """key → {"fused", "best_single", "same_experiment_single", "tasks"} over shared tasks."""
        tasks = [t for t in self.fused if t in self.best]
        out: dict[str, dict[str, float | None]] = {}
        for key in FUSION_KEYS:
            acc = {"fused": _Mean(), "best_single": _Mean(), "same_experiment_single": _Mean()}
            for task in tasks:
                acc["fused"].add(self.fused[task].get(key))
                acc["best_single"].add(self.best[task].get(key))
                if task in self.same:
                    acc["same_experiment_single"].add(self.same[task][key].value)
            out[key] = {name: mean.value for name, mean in acc.items()} | {"tasks": len(tasks)}
        return out


def summarise(cells: Iterable[dict[str, Any]]) -> Summary:
    """Group cell rows into Tables I–IV, the R² > 0.7 share and the waypoint hit rate, streaming."""
    summariser = Summariser()
    for cell in cells:
        summariser.add(cell)
    return summariser.summary()


class Summariser:
    """``summarise`` one cell at a time (``add``), e.g. as a study's chunks arrive in order;
    ``summary()`` groups the cells added so far. The means sum in the order the cells come."""

    def __init__(self) -> None:
        self._self: dict[str, dict[str, dict[int, _Mean]]] = {}
        self._cross: dict[str, dict[str, dict[tuple[int, int], _Mean]]] = {}
        self._self_rows: dict[str, dict[Any, list[_Mean]]] = {}  # the same means, by group
        self._cross_rows: dict[str, dict[Any, list[_Mean]]] = {}
        self._good: dict[str, dict[str, dict[str, _Mean]]] = {}
        self._verified: dict[str, dict[str, dict[str, _Mean]]] = {}
        self._hits: dict[str, _Mean] = {}
        self._fusion = _FusionGain()
        self._counts = Summary()
        self._experiments: set[int] = set()
        self._templates: set[str] = set()
        self._tasks: set[str] = set()

    def add_all(self, cells: Iterable[dict[str, Any]]) -> None:
        for cell in cells:
            self.add(cell)

    def add(self, cell: dict[str, Any]) -> None:
        summary = self._counts
        method, status = cell["method"], cell["status"]
        if method == "tpi":
            self._templates.add(cell["template"])
            self._tasks.add(cell["task"])
        counts = summary.cells.setdefault(method, {})
        counts[status] = counts.get(status, 0) + 1
        if cell.get("problem"):
            summary.problems[cell["problem"]] = summary.problems.get(cell["problem"], 0) + 1
        out, inp = cell["task_experiment"], cell["template_experiment"]
        self._experiments.update((out, inp))
        if cell.get("waypoint_hit") is not None:
            self._hits.setdefault(method, _Mean()).add(float(cell["waypoint_hit"]))
        if status != OK:
            return
        evidence = cell.get("evidence") or "features"
        by_evidence = summary.evidence.setdefault(method, {})
        by_evidence[evidence] = by_evidence.get(evidence, 0) + 1
        self._fusion.add(cell)
        values = [cell.get(key) for key in METRIC_KEYS]
        if cell["template"] == cell["task"]:
            _add_row(self._self, self._self_rows, method, out, values)
        _add_row(self._cross, self._cross_rows, method, (out, inp), values)
        for space, basis, key in _R2_KEYS:
            r2 = cell.get(key)
            if r2 is not None:
                accs = (self._good, self._verified) if evidence == "features" else (self._good,)
                for acc in accs:
                    good = acc.setdefault(method, {}).setdefault(space, {})
                    good.setdefault(basis, _Mean()).add(float(r2 > R2_GOOD))

    def summary(self) -> Summary:
        """The ``Summary`` of the cells added so far."""
        counts = self._counts
        summary = Summary(
            cells={m: dict(c) for m, c in counts.cells.items()},
            problems=dict(counts.problems),
            evidence={m: dict(e) for m, e in counts.evidence.items()},
        )
        summary.experiments = tuple(sorted(self._experiments))
        summary.templates, summary.tasks = len(self._templates), len(self._tasks)
        summary.self_mapping = _values(self._self)
        summary.matrix = _values(self._cross)
        summary.good_share = _values(self._good)
        summary.good_share_verified = _values(self._verified)
        summary.waypoint_hits = {m: acc.value for m, acc in self._hits.items()}
        summary.waypoint_cases = {m: acc.count for m, acc in self._hits.items()}
        if self._fusion.fused:
            summary.fusion = self._fusion.means()
        return summary


_R2_KEYS = [(s, b, metric_key("r2", b, s)) for s in METRIC_SPACES for b in BASES]


def _add_row(
    tree: dict[str, dict[str, dict[Any, _Mean]]],
    rows: dict[str, dict[Any, list[_Mean]]],
    method: str,
    group: Any,
    values: list[Any],
) -> None:
    """Add a cell's ``METRIC_KEYS`` values to ``tree[method][key][group]`` (a new group gets a
    ``_Mean`` under every key, in key order), reaching the group's means through ``rows``."""
    by_group = rows.setdefault(method, {})
    means = by_group.get(group)
    if means is None:
        by_key = tree.setdefault(method, {})
        means = by_group[group] = [_Mean() for _ in METRIC_KEYS]
        for key, mean in zip(METRIC_KEYS, means, strict=True):
            by_key.setdefault(key, {})[group] = mean
    for mean, value in zip(means, values, strict=True):
        if value is not None and math.isfinite(value):
            mean.total += value
            mean.count += 1


def _values(tree: dict) -> dict:
    """Replace every ``_Mean`` leaf of a nested dict by its value."""
    return {k: (v.value if isinstance(v, _Mean) else _values(v)) for k, v in tree.items()}


def planned_share(summary: Summary, method: str) -> float | None:
    """Share of a method's cells that got a plan (status ``ok`` or ``no_human_path``)."""
    counts = summary.cells.get(method, {})
    total = sum(counts.values())
    return (counts.get(OK, 0) + counts.get(NO_HUMAN, 0)) / total if total else None


def write_csv(cells: Iterable[dict[str, Any]], path: Path) -> None:
    """The full matrix as CSV, one row per cell, metrics empty where missing (atomic)."""
    with _CellFiles(csv_path=path) as files:
        for cell in cells:
            files.add(cell)


def write_json(cells: Iterable[dict[str, Any]], path: Path) -> None:
    """The full matrix as one JSON array of cell objects, written row by row (atomic)."""
    with _CellFiles(json_path=path) as files:
        for cell in cells:
            files.add(cell)


def csv_row(cell: dict[str, Any]) -> list[Any]:
    """A cell's row of ``cells.csv``: the ``COLUMNS`` in order, "" where missing."""
    return ["" if cell.get(k) is None else cell[k] for k in COLUMNS]


_ENCODE = json.JSONEncoder(allow_nan=False).encode  # json.dumps(..., allow_nan=False)


def json_entry(cell: dict[str, Any]) -> str:
    """A cell's object in ``cells.json``: every one of ``COLUMNS``, ``null`` where missing."""
    return _ENCODE({k: cell.get(k) for k in COLUMNS})


@dataclass(frozen=True)
class CellText:
    """Cells formatted for the three matrix files, so that a worker formats its chunk's rows
    and the files are joined from the chunks' texts in order (``join_tables``): ``jsonl``
    their ``cells.jsonl`` lines, ``csv`` their ``cells.csv`` rows (CRLF, as ``csv`` writes
    them), ``json`` their ``cells.json`` objects joined by ",\\n" ("" for no cells)."""

    jsonl: str
    csv: str
    json: str

    @classmethod
    def of(cls, cells: Iterable[dict[str, Any]]) -> CellText:
        lines, entries = [], []
        rows = io.StringIO()
        write = csv.writer(rows).writerow
        for cell in cells:
            line = _ENCODE(cell)
            lines.append(line)
            # a cell with every column, in order, is its own cells.json object
            entries.append(line if tuple(cell) == COLUMNS else json_entry(cell))
            write(csv_row(cell))
        return cls("".join(f"{line}\n" for line in lines), rows.getvalue(), ",\n".join(entries))


def join_tables(texts: Iterable[tuple[str, str]], out_dir: Path) -> None:
    """``cells.csv`` and ``cells.json`` from chunks' (``CellText.csv``, ``CellText.json``) in
    order (each file atomic): the same bytes as ``write_tables`` of their cells."""
    with ExitStack() as stack:
        paths = [stack.enter_context(atomic_path(out_dir / n, overwrite=True))
                 for n in ("cells.csv", "cells.json")]  # fmt: skip
        csv_file = stack.enter_context(open(paths[0], "w", newline="", encoding="utf-8"))
        json_file = stack.enter_context(open(paths[1], "w", encoding="utf-8"))
        header = io.StringIO()
        csv.writer(header).writerow(COLUMNS)
        csv_file.write(header.getvalue())
        json_file.write("[")
        first = True
        for rows, objects in texts:
            csv_file.write(rows)
            if objects:
                json_file.write("\n" if first else ",\n")
                json_file.write(objects)
                first = False
        json_file.write("\n]\n")


class _CellFiles:
    """``cells.csv`` and/or ``cells.json`` written together, one ``add`` per cell (atomic)."""

    def __init__(self, csv_path: Path | None = None, json_path: Path | None = None) -> None:
        self._paths = (csv_path, json_path)
        self._stack = ExitStack()
        self._csv: Any = None
        self._json: Any = None
        self._rows = 0

    def __enter__(self) -> _CellFiles:
        csv_path, json_path = self._paths
        with ExitStack() as stack:
            if csv_path is not None:
                tmp = stack.enter_context(atomic_path(csv_path, overwrite=True))
                f = stack.enter_context(open(tmp, "w", newline="", encoding="utf-8"))
                self._csv = csv.writer(f)
                self._csv.writerow(COLUMNS)
            if json_path is not None:
                tmp = stack.enter_context(atomic_path(json_path, overwrite=True))
                self._json = stack.enter_context(open(tmp, "w", encoding="utf-8"))
                self._json.write("[")
            self._stack = stack.pop_all()
        return self

    def add(self, cell: dict[str, Any]) -> None:
        if self._csv is not None:
            self._csv.writerow(csv_row(cell))
        if self._json is not None:
            self._json.write(",\n" if self._rows else "\n")
            self._json.write(json_entry(cell))
        self._rows += 1

    def __exit__(self, *exc: Any) -> None:
        if self._json is not None and exc[0] is None:
            self._json.write("\n]\n")
        self._stack.__exit__(*exc)


def write_report(cells_path: Path, out_dir: Path) -> Summary:
    """From ``cells.jsonl``: ``summary.json``, ``cells.csv``, ``cells.json``; the summary.

    One streaming pass over the cells feeds the summary and both matrix files (``write_summary``
    and ``write_tables`` do each alone). The report itself (``report.md``, ``report.html``) is
    ``document.write_documents``, once the figures it links exist.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    with _CellFiles(out_dir / "cells.csv", out_dir / "cells.json") as files:

        def written() -> Iterator[dict[str, Any]]:
            for cell in read_cells(cells_path):
                files.add(cell)
                yield cell

        summary = summarise(written())
    write_summary_json(summary, out_dir)
    return summary


def write_summary(cells_path: Path, out_dir: Path) -> Summary:
    """``summary.json`` from ``cells.jsonl``; the summary."""
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = summarise(read_cells(cells_path))
    write_summary_json(summary, out_dir)
    return summary


def write_tables(cells_path: Path, out_dir: Path) -> None:
    """``cells.csv`` and ``cells.json`` from ``cells.jsonl``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    with _CellFiles(out_dir / "cells.csv", out_dir / "cells.json") as files:
        for cell in read_cells(cells_path):
            files.add(cell)


def write_summary_json(summary: Summary, out_dir: Path) -> None:
    """``summary.json`` of ``summary`` (atomic)."""
    with atomic_path(out_dir / "summary.json", overwrite=True) as tmp:
        tmp.write_text(json.dumps(summary.to_json(), indent=1, allow_nan=False) + "\n")


def summary_lines(summary: Summary, *, space: str = "left") -> list[str]:
    """A short terminal summary: self-mapping R², the R² > 0.7 share and hit rate, per method."""
    lines = []
    for method, counts in summary.cells.items():
        shown = ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
        lines.append(f"{method}: {shown} cells")
        share, by_evidence = planned_share(summary, method), summary.evidence.get(method, {})
        if share is not None and by_evidence:
            kinds = ", ".join(f"{n} {e}" for e, n in sorted(by_evidence.items()))
            lines.append(f"  planned {100 * share:.1f}% ({kinds})")
        for basis in BASES:
            own = summary.self_mapping.get(method, {}).get(metric_key("r2", basis, space), {})
            good = summary.good_share.get(method, {}).get(space, {}).get(basis)
            per_exp = " ".join(f"exp{e} {fixed(v, 'r2')}" for e, v in sorted(own.items()))
            share = "–" if good is None else f"{100 * good:.1f}%"
            lines.append(
                f"  {space} {basis:>4} basis: R² > {R2_GOOD} in {share} of cells"
                + (f"; self-mapping R² {per_exp}" if per_exp else "")
            )
        rate = summary.waypoint_hits.get(method)
        if rate is not None:
            lines.append(
                f"  waypoint hit rate {100 * rate:.1f}% of {summary.waypoint_cases[method]} "
                "experiment-5 cases"
            )
    lines.append(f"paper (iCub, image, time basis): R² > 0.7 in {100 * PAPER.share_r2_good:.0f}%")
    return lines
