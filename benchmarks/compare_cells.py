"""Compare the cells of two evaluations: the same rows, fields and values (floats within a tol).

    python benchmarks/compare_cells.py A/cells.json B/cells.json [--tol 1e-9]

Rows are matched by (template, task, method); ``cells.jsonl`` files work too. Prints the number
of cells, whether they are identical bit for bit, and the largest relative difference of a
float field; exits 1 when a field differs beyond ``--tol`` (0: any difference).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

Key = tuple[str, str, str]


def load(path: Path) -> dict[Key, dict[str, Any]]:
    """The cells of a ``cells.json`` (one array) or ``cells.jsonl`` (one object per line)."""
    text = path.read_text(encoding="utf-8")
    if path.suffix == ".json":
        rows = json.loads(text)
    else:
        rows = [json.loads(line) for line in text.split("\n") if line.strip()]
    return {(r["template"], r["task"], r["method"]): r for r in rows}


def compare(a: dict[Key, dict[str, Any]], b: dict[Key, dict[str, Any]], tol: float) -> list[str]:
    """Lines naming each difference beyond ``tol`` (relative, for floats), and a last summary."""
    problems = [
        f"cell {k} only in {'the first' if k in a else 'the second'}" for k in a.keys() ^ b.keys()
    ]
    worst, identical = 0.0, not problems
    for key in a.keys() & b.keys():
        x, y = a[key], b[key]
        for field in x.keys() | y.keys():
            u, v = x.get(field), y.get(field)
            if u == v and type(u) is type(v):
                continue
            identical = False
            if isinstance(u, float) and isinstance(v, float):
                worst = max(worst, abs(u - v) / max(1.0, abs(u)))
                if abs(u - v) <= tol * max(1.0, abs(u)):
                    continue
            problems.append(f"cell {key} field {field}: {u!r} != {v!r}")
    problems.append(
        f"{len(a)} and {len(b)} cells; identical bit for bit: {identical}; largest relative "
        f"float difference {worst:.3g}; {len(problems)} beyond tolerance {tol:g}"
    )
    return problems


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("first", type=Path)
    parser.add_argument("second", type=Path)
    parser.add_argument("--tol", type=float, default=0.0)
    args = parser.parse_args()
    lines = compare(load(args.first), load(args.second), args.tol)
    print("\n".join(lines[:20] + lines[-1:] if len(lines) > 21 else lines))
    sys.exit(1 if len(lines) > 1 else 0)


if __name__ == "__main__":
    main()
