"""Path metrics of the paper (V-D): APD (12), MSD (13) and R² (14) of a plan against a human path.

Paths are (p, d) or (p, m, d) arrays of the same units (px or mm); the shorter is lengthened to
the longer's number of points by ``tpi_logs.resample`` (``basis="time"``, the paper), or both are
resampled uniformly in arc length (``basis="arc"``). R² is the vector correlation exactly as
printed in (14), not squared: 1 for paths that agree up to a translation, -1 for a reversed line,
NaN when a path does not move. ``path_metrics`` is the entry point for one pair,
``path_metrics_many`` for many, and ``keyed_metrics`` gives every metric of many pairs of one
space over both bases under its key ``metric_key(metric, basis, space)``, e.g. ``r2_time_3d``
(the cross-validation's cells and a planned task's console both use it).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from tpi_logs.choices import BASES, METRICS, Basis, Metric, MetricSpace, check
from tpi_logs.errors import InvalidArgumentError
from tpi_logs.resample import resample, resample_many


@dataclass(frozen=True)
class PathMetrics:
    """APD (path units), MSD (squared path units) and R² of one plan against a human path.

    Fields are floats for one pair and arrays (B,) for ``equal_length_metrics`` on a batch.
    """

    apd: float | np.ndarray
    msd: float | np.ndarray
    r2: float | np.ndarray


def _check_comparable(a: np.ndarray, b: np.ndarray) -> None:
    """Plan and human path are both (p >= 2, d) or (p >= 2, m, d), the same trailing shape."""
    if a.shape[1:] != b.shape[1:] or a.ndim not in (2, 3):
        raise InvalidArgumentError(f"paths {a.shape} and {b.shape} are not comparable")
    if len(a) < 2 or len(b) < 2:
        raise InvalidArgumentError(f"paths need >= 2 points; got {a.shape} and {b.shape}")


def equal_length_metrics(plan: np.ndarray, human: np.ndarray) -> PathMetrics:
    """APD, MSD and R² of equally long paths (..., N, d), vectorised over the leading axes."""
    a = np.asarray(plan, dtype=float)
    b = np.asarray(human, dtype=float)
    if a.shape != b.shape:
        raise InvalidArgumentError(f"paths must have the same shape; got {a.shape} and {b.shape}")
    la = np.linalg.norm(np.diff(a, axis=-2), axis=-1).sum(-1)
    lb = np.linalg.norm(np.diff(b, axis=-2), axis=-1).sum(-1)
    apd = np.abs(la - lb)
    msd = ((a - b) ** 2).sum(-1).mean(-1)
    ca = a - a.mean(-2, keepdims=True)
    cb = b - b.mean(-2, keepdims=True)
    num = (ca * cb).sum((-1, -2))
    den = np.sqrt((ca**2).sum((-1, -2)) * (cb**2).sum((-1, -2)))
    r2 = np.divide(num, den, out=np.full(np.shape(num), np.nan), where=den > 0)
    if np.ndim(apd) == 0:
        return PathMetrics(float(apd), float(msd), float(r2))
    return PathMetrics(apd, msd, r2)


def path_metrics(
    plan_path: np.ndarray, human_path: np.ndarray, *, basis: Basis = "time"
) -> PathMetrics:
    """Metrics of a planned path against the human one (both (p, d) or (p, m, d)).

    ``basis="time"`` lengthens the shorter path to the longer one's number of points (the
    paper); ``basis="arc"`` resamples both to that number of points, uniformly in length. With
    several markers (p, m, d) each point is the stacked (m·d) vector of all markers.
    """
    check("basis", basis, BASES)
    a = np.asarray(plan_path, dtype=float)
    b = np.asarray(human_path, dtype=float)
    _check_comparable(a, b)
    n = max(len(a), len(b))
    if basis == "arc" or len(a) != n:
        a = resample(a, n, basis=basis)
    if basis == "arc" or len(b) != n:
        b = resample(b, n, basis=basis)
    return equal_length_metrics(a.reshape(n, -1), b.reshape(n, -1))


def path_metrics_many(
    plans: Sequence[np.ndarray],
    humans: Sequence[np.ndarray],
    *,
    basis: Basis = "time",
    humans_resampled: bool = False,
) -> PathMetrics:
    """``path_metrics`` of many (plan, human) pairs at once, arrays (B,); equal to the loop.

    ``humans_resampled``: each human path is already what ``path_metrics`` compares, resampled
    to n = max(len(plan), len(human)) points in ``basis`` (``human_at``; e.g. kept from an
    earlier call with another plan of the same length), and is used as it is.
    """
    check("basis", basis, BASES)
    a = [np.asarray(p, dtype=float) for p in plans]
    b = [np.asarray(h, dtype=float) for h in humans]
    if len(a) != len(b):
        raise InvalidArgumentError(f"{len(a)} plans but {len(b)} human paths")
    for p, h in zip(a, b, strict=True):
        _check_comparable(p, h)
    sizes = [max(len(p), len(h)) for p, h in zip(a, b, strict=True)]
    both = a + b
    todo = [
        i
        for i, p in enumerate(both)
        if (basis == "arc" or len(p) != sizes[i % len(a)])
        and not (humans_resampled and i >= len(a))
    ]
    keys = [(id(both[i]), sizes[i % len(a)]) for i in todo]
    unique = dict(zip(keys, todo, strict=True))  # a path shared by several pairs: resampled once
    made = resample_many([both[i] for i in unique.values()], [n for _, n in unique], basis=basis)
    resampled = dict(zip(unique, made, strict=True))
    for i, key in zip(todo, keys, strict=True):
        both[i] = resampled[key]
    values = np.full((3, len(a)), np.nan)
    for n in set(sizes):
        group = [i for i, m in enumerate(sizes) if m == n]
        same = equal_length_metrics(
            np.stack([both[i].reshape(n, -1) for i in group]),
            np.stack([both[len(a) + i].reshape(n, -1) for i in group]),
        )
        values[:, group] = same.apd, same.msd, same.r2
    return PathMetrics(*values)


def metric_key(metric: Metric, basis: Basis, space: MetricSpace) -> str:
    """The name of one metric, e.g. ``r2_time_left``: a cell's column, a console's key."""
    return f"{metric}_{basis}_{space}"


def keyed_metrics(
    space: MetricSpace,
    plans: Sequence[np.ndarray],
    humans: Sequence[np.ndarray],
    *,
    resampled: Mapping[Basis, Sequence[np.ndarray]] | None = None,
) -> dict[str, np.ndarray]:
    """Every metric of many (plan, human) pairs of one ``space`` over both bases.

    ``resampled[basis]``, when given, are the human paths already resampled for that basis
    (``human_at``), used instead of resampling ``humans`` again.

    Returns
    -------
    dict
        ``metric_key(metric, basis, space)`` → array (B,) for the B pairs, by
        ``path_metrics_many`` on each basis.
    """
    out: dict[str, np.ndarray] = {}
    for basis in BASES:
        if resampled is None:
            values = path_metrics_many(plans, humans, basis=basis)
        else:
            values = path_metrics_many(plans, resampled[basis], basis=basis, humans_resampled=True)
        for metric in METRICS:
            out[metric_key(metric, basis, space)] = np.asarray(getattr(values, metric))
    return out


def human_at(
    humans: Sequence[np.ndarray], sizes: Sequence[int], *, basis: Basis = "time"
) -> list[np.ndarray]:
    """Each human path as ``path_metrics`` compares it with a plan of ``sizes[b]`` points:
    resampled to n = max(size, len(human)) in ``basis`` (one batch), or as it is in the time
    basis when it has n points already."""
    check("basis", basis, BASES)
    b = [np.asarray(h, dtype=float) for h in humans]
    n = [max(int(m), len(h)) for h, m in zip(b, sizes, strict=True)]
    todo = [i for i, h in enumerate(b) if basis == "arc" or len(h) != n[i]]
    made = resample_many([b[i] for i in todo], [n[i] for i in todo], basis=basis)
    for i, h in zip(todo, made, strict=True):
        b[i] = h
    return b
