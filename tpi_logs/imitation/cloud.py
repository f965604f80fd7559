"""Candidate clouds: the grid points within radius ρ of each mapped, sub-pixel path point (IV-A).

The grid has step ``grid`` (1 px in image space, e.g. 1 mm in world metres) and its origin at 0.
Each cloud is stored compactly as the grid index of the grid point nearest the mapped point
(``base``) plus a validity mask over a fixed box of offsets around it, so thousands of clouds fit
in memory and the route can exploit the lattice. The nearest grid point is always a candidate,
even when ρ is smaller than half a grid step, so no cloud is ever empty.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from tpi_logs.errors import InvalidArgumentError

MAX_CLOUD_CELLS = 33 * 33
"""Most grid cells a candidate cloud's box may hold (a radius of 16 grid steps in 2-D, 4 in 3-D):
the route's work grows with the square of it, so a larger box runs for minutes or out of memory."""


@dataclass
class Cloud:
    """Candidates of many path points: ``base`` (..., d) grid indices, ``valid`` (..., S**d)."""

    base: np.ndarray  # (..., d) int64: nearest grid point of each mapped point, in grid steps
    valid: np.ndarray  # (..., S**d) bool over the box offsets, C order
    grid: float  # grid step, in the path's units
    radius: float  # ρ, in the path's units

    @property
    def dim(self) -> int:
        """Spatial dimension d."""
        return self.base.shape[-1]

    @property
    def half(self) -> int:
        """Half-width R of the offset box, in grid steps (box side S = 2R + 1)."""
        return box_half(self.radius, self.grid)

    @property
    def offsets(self) -> np.ndarray:
        """(S**d, d) integer offsets of the box around ``base``, C order (read-only, shared)."""
        return box_offsets(self.half, self.dim)

    def points(self) -> np.ndarray:
        """Positions (..., S**d, d) of all box cells; only those with ``valid`` are candidates."""
        return self.grid * (self.base[..., None, :] + self.offsets).astype(float)

    def counts(self) -> np.ndarray:
        """Number of candidates (...,) of each path point."""
        return self.valid.sum(-1)

    def steps(self) -> list[np.ndarray]:
        """The candidates of each step as (n, d) arrays, all markers of the step together."""
        positions, valid = self.points(), np.asarray(self.valid, dtype=bool)
        d = positions.shape[-1]
        return [positions[i][valid[i]].reshape(-1, d) for i in range(len(valid))]


@cache
def box_offsets(half: int, dim: int) -> np.ndarray:
    """(S**d, d) integer offsets of the box of half-width ``half``, C order; made once per box."""
    side = np.arange(-half, half + 1)
    mesh = np.meshgrid(*([side] * dim), indexing="ij")
    out = np.stack([m.ravel() for m in mesh], axis=-1)
    out.flags.writeable = False
    return out


def box_half(radius: float, grid: float) -> int:
    """Half-width of the offset box that holds every grid point within ``radius``."""
    return math.floor(radius / grid + 0.5 + 1e-9)


@cache
def max_radius_steps(dim: int) -> int:
    """Largest cloud radius, in grid steps, whose box of ``dim`` dimensions fits the limit."""
    half = 0
    while (2 * half + 3) ** dim <= MAX_CLOUD_CELLS:
        half += 1
    return half


def check_cloud(
    radius: float, grid: float, dim: int, *, names: tuple[str, str] = ("radius", "grid")
) -> None:
    """Refuse a ``radius``/``grid`` pair whose clouds would be unbounded; names the argument.

    ``grid`` must be a positive finite step and ``radius`` lie in ``[0, k * grid]`` with ``k``
    from :func:`max_radius_steps` (16 in 2-D, 4 in 3-D), so no cloud holds more than
    :data:`MAX_CLOUD_CELLS` candidates.
    """
    if not (math.isfinite(grid) and grid > 0):
        raise InvalidArgumentError(
            f"{names[1]} {grid!r}: must be a positive finite step", argument=names[1]
        )
    steps = max_radius_steps(dim)
    if not (math.isfinite(radius) and 0 <= radius <= steps * grid):
        raise InvalidArgumentError(
            f"{names[0]} {radius!r}: must be between 0 and {steps * grid:g} ({steps} steps of "
            f"{names[1]} {grid:g}) in {dim}-D, so a cloud holds at most {MAX_CLOUD_CELLS} "
            "candidates",
            argument=names[0],
        )


def candidate_cloud(mapped: np.ndarray, radius: float = 2.0, grid: float = 1.0) -> Cloud:
    """Candidates around mapped points (..., d): grid points at distance ≤ ``radius``.

    ``radius`` and ``grid`` are checked by :func:`check_cloud`.
    """
    mapped = np.asarray(mapped, dtype=float)
    check_cloud(radius, grid, mapped.shape[-1] if mapped.ndim else 0)
    pts = mapped / grid
    if not np.isfinite(pts).all():
        raise InvalidArgumentError("cloud: the mapped path contains NaN or inf")
    if pts.size and np.abs(pts).max() > 2.0**52:
        raise InvalidArgumentError(f"grid {grid!r}: too fine for coordinates of {mapped.max():g}")
    base = np.rint(pts).astype(np.int64)
    frac = pts - base  # in [-0.5, 0.5] per axis
    half = box_half(radius, grid)
    side = np.arange(-half, half + 1, dtype=float)
    d = pts.shape[-1]
    lead = pts.shape[:-1]
    flat = frac.reshape(-1, d).T  # (d, M): points last, so inner loops are long
    # Squared distance over all axes but the last, then one comparison against the last axis:
    # the (S**d, M) result is written as booleans, without an (S**d, M) float temporary.
    room = np.full((1,) * (d - 1) + (flat.shape[1],), (radius / grid) ** 2 * (1 + 1e-12))
    for a in range(d - 1):
        e = (side[:, None] - flat[a]) ** 2  # (S, M)
        room = room - e.reshape((1,) * a + (len(side),) + (1,) * (d - a - 2) + (-1,))
    last = (side[:, None] - flat[d - 1]) ** 2  # (S, M)
    inside = (last <= room[..., None, :]).reshape(-1, flat.shape[1])
    inside[inside.shape[0] // 2] = True  # the nearest grid point, the box centre
    valid = np.ascontiguousarray(inside.T).reshape((*lead, -1))
    return Cloud(base, valid, float(grid), float(radius))
