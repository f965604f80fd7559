"""``Plan``: one imitated path and how it was made, and the solved batch its arrays view.

A plan's warp and candidate cloud are views of its batch's arrays (``Solved``), made when first
asked for, so planning many at once copies nothing per plan.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from tpi_logs.imitation.cloud import Cloud
from tpi_logs.imitation.warp import Warp, WarpBatch

__all__ = ["Plan", "Solved"]


@dataclass
class Solved:
    """The arrays of one solved batch, shared by its plans (so making a plan copies nothing)."""

    base: np.ndarray  # (n, m, P, d) cloud base
    valid: np.ndarray  # (n, m, P, S**d)
    grid: float
    radius: float
    make_warps: Callable[[], WarpBatch]  # the batch's warps, made when first asked for
    warnings: Sequence[tuple[str, ...]]  # (n,) each warp's warnings

    @cached_property
    def warps(self) -> WarpBatch:
        """The batch's warps (``WarpBatch``)."""
        return self.make_warps()


@dataclass
class Plan:
    """One imitated path and how it was made (units are the template path's: px or metres)."""

    path: np.ndarray  # routed path, the template path's shape (p, d) or (p, m, d)
    mapped: np.ndarray  # warped template path (plus the "blend" or "scaled" correction and
    # the "spread" IPA shift) before routing
    control_source: np.ndarray  # (k', d) template control points used, IPA pairs appended
    control_target: np.ndarray  # (k', d) their task positions
    cost: np.ndarray  # route energy (eq 9) per marker: () for (p, d) paths, (m,) otherwise
    ipa_iterations: int  # re-warps done by Iterative Plan Adjustment (0: none needed)
    converged: bool  # every waypoint met and every obstacle clear (True without constraints)
    waypoints_met: np.ndarray  # (w,) bool
    obstacles_clear: np.ndarray  # (o,) bool
    warnings: tuple[str, ...] = ()
    routes: tuple[np.ndarray, ...] = ()  # the routed path after 0, 1, … re-warps; last is path
    lattice: np.ndarray | None = None  # the final route's grid points, which ``refine="taut"``
    # moved within their cells to give path (the path itself with ``refine="lattice"``)
    _solved: Solved | None = field(default=None, repr=False, compare=False)
    _index: int = field(default=0, repr=False, compare=False)

    @cached_property
    def warp(self) -> Warp:
        """The final warp (template → task)."""
        return self._solved.warps[self._index]

    @cached_property
    def cloud(self) -> Cloud:
        """Candidates per path point; ``cloud.base`` has the shape of ``path``."""
        solved, p = self._solved, len(self.path)
        base = solved.base[self._index, :, :p].swapaxes(0, 1)  # (p, m, d)
        valid = solved.valid[self._index, :, :p].swapaxes(0, 1)
        if self.path.ndim == 2:
            base, valid = base[:, 0], valid[:, 0]
        return Cloud(base, valid, solved.grid, solved.radius)

    @property
    def bending_energy(self) -> float:
        """Bending energy of the final warp (``Warp.bending_energy``)."""
        return float(self._solved.warps.bending_energy[self._index])
