"""The study's part files: one JSONL of cells (and one npz of plans) per chunk, joined in order.

Each chunk's cells are written to their own part as the chunk arrives; the parts are joined in
chunk order, so the result does not depend on the schedule and no N×N plans are ever held.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from tpi_logs.atomic import atomic_path
from tpi_logs.evaluation.cells import Cell


def write_part(path: Path, cells: list[Cell], lines: str | None = None) -> None:
    """One chunk's cells as JSONL, written in place: parts live in the study's own scratch folder,
    which a failed run leaves for the next one to remove, so they need no temporary or flush.
    ``lines``: the cells' JSONL already formatted (by the worker that made them)."""
    with open(path, "x", encoding="utf-8") as f:
        if lines is not None:
            f.write(lines)
        else:
            f.writelines(json.dumps(cell, allow_nan=False) + "\n" for cell in cells)


def write_plans(path: Path, plans: list[tuple[int, int, np.ndarray]]) -> None:
    """One chunk's left-camera plans as ``npz`` (scratch, as ``write_part``)."""
    if not plans:
        return
    lengths = np.array([len(p) for _, _, p in plans])
    with open(path, "xb") as f:
        np.savez(
            f,
            experiments=np.array([(a, b) for a, b, _ in plans], dtype=np.int16),
            lengths=lengths,
            points=np.concatenate([p for _, _, p in plans]),
        )


def join(parts: list[Path], out: Path) -> int:
    """Concatenate JSONL parts into ``out`` (temp file + rename); returns the number of lines."""
    count = 0
    with atomic_path(out, overwrite=True) as tmp, open(tmp, "w", encoding="utf-8") as f:
        for part in parts:
            with open(part, encoding="utf-8") as src:
                for line in src:
                    f.write(line)
                    count += 1
    return count


def join_plans(parts: list[Path], out: Path) -> Path | None:
    """All left-camera plans in one ``npz`` (experiments (n, 2) in/out, lengths, points)."""
    if not parts:
        return None
    loaded = [np.load(p) for p in parts]
    with atomic_path(out, overwrite=True) as tmp:
        np.savez(
            tmp,
            **{
                k: np.concatenate([z[k] for z in loaded])
                for k in ("experiments", "lengths", "points")
            },
        )
    return out


def iter_plans(path: Path) -> Iterator[tuple[int, int, np.ndarray]]:
    """(input experiment, output experiment, left-camera hand plan) from ``plans.npz``."""
    with np.load(path) as z:
        ends = np.cumsum(z["lengths"])
        points = z["points"]
        for (a, b), end, n in zip(z["experiments"], ends, z["lengths"], strict=True):
            yield int(a), int(b), points[end - n : end]
