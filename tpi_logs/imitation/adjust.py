"""Iterative Plan Adjustment (paper, IV-C): waypoints to pass and, beyond the paper, obstacles.

After a route is planned, each constraint is checked on the designated marker's route (the hand,
the last marker, by default). A missed waypoint is fixed at the route step nearest to it. By
default (``adjust="pair"``, the paper's rule) that step becomes a new control pair (its template
point → the waypoint) for the warp, which bends the path around it in space. ``adjust="spread"``
instead gives the warped path a smooth displacement that is the miss at that step (chosen once
per waypoint, the misses accumulated over the iterations) and fades to 0 at the path's ends and
at the other fixed steps (``spread_shift``): a bump along the path rather than a bend in space.
``adjust="neighbourhood"`` pairs the steps 3% of the path before and after that step too, each
moved by the same offset, so the stretch around it moves onto the waypoint as a whole
(``batch._neighbours``).

Measured (README, "Recorded demonstrations"): on the recorded via-point reaches of
``../shared/realdemos`` spread is a little closer to the human (mean arc-length MSD 0.96 of
DMP's against 1.00 for pair, both with the thin-plate kernel), but on the sample world's
experiment-5 tasks (75 templates × 15 tasks) it is worse for the typical cell (median left-camera
MSD 223 against 211 px², 3-D 4214 against 3907 mm²; its mean is lower, 636 against 17363 px²,
because it has no pair outliers), so pair stays the default.

A route step inside an obstacle's disc/sphere grown by its margin is pushed out the same way
(a control pair, or a smooth displacement under ``"spread"``): the deepest offending step goes
to the point on the grown boundary straight out from the centre, plus a clearance of one cloud
radius so that the routed point, which may sit up to ρ from the warped one, stays outside too.
The caller re-warps with the extra pairs or shifts and repeats (``plan.imitate_batch``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from tpi_logs.errors import InvalidArgumentError


@dataclass(frozen=True)
class Waypoint:
    """A point the route must pass within ``tolerance`` of (path units: px or metres)."""

    position: np.ndarray  # (d,)
    tolerance: float = 3.0


@dataclass(frozen=True)
class Obstacle:
    """A disc (2-D) or sphere (3-D) the route must stay ``margin`` outside of."""

    centre: np.ndarray  # (d,)
    radius: float
    margin: float = 0.0


@dataclass
class Check:
    """Which constraints a route meets, and the control pairs that would fix the rest."""

    waypoints_met: np.ndarray  # (w,) bool
    obstacles_clear: np.ndarray  # (o,) bool
    steps: list[int]  # route steps to re-pin, one per unmet constraint
    targets: list[np.ndarray]  # (d,) task-space positions for those steps

    @property
    def satisfied(self) -> bool:
        """True when every waypoint is met and every obstacle is clear."""
        return bool(self.waypoints_met.all() and self.obstacles_clear.all())


def check_constraints(
    route: np.ndarray,
    waypoints: Sequence[Waypoint],
    obstacles: Sequence[Obstacle],
    clearance: float,
) -> Check:
    """Check a route (p, d) against the constraints; step 0, the fixed start, is never moved."""
    steps: list[int] = []
    targets: list[np.ndarray] = []
    met = np.ones(len(waypoints), bool)
    for i, wp in enumerate(waypoints):
        dist = np.linalg.norm(route - wp.position, axis=1)
        met[i] = dist.min() <= wp.tolerance
        if not met[i] and len(route) > 1:
            steps.append(1 + int(np.argmin(dist[1:])))
            targets.append(np.asarray(wp.position, float))
    clear = np.ones(len(obstacles), bool)
    for i, ob in enumerate(obstacles):
        outward = route - ob.centre
        dist = np.linalg.norm(outward, axis=1)
        reach = ob.radius + ob.margin
        clear[i] = (dist[1:] >= reach).all()
        if not clear[i]:
            step = 1 + int(np.argmin(dist[1:]))
            away = outward[step] / dist[step] if dist[step] > 0 else np.eye(route.shape[1])[0]
            steps.append(step)
            targets.append(ob.centre + (reach + clearance) * away)
    return Check(met, clear, steps, targets)


def as_waypoints(
    waypoints: Sequence[Waypoint] | np.ndarray | None, d: int, tolerance: float | None = None
) -> list[Waypoint]:
    """Waypoints of dimension d from Waypoint objects or an (n, d) array of positions.

    ``tolerance`` applies to array rows (default ``Waypoint.tolerance``) and, when given,
    must be finite and >= 0. A wrong shape, NaN or inf raises ``InvalidArgumentError``.
    """
    if tolerance is not None and not (np.isfinite(tolerance) and tolerance >= 0):
        raise InvalidArgumentError(f"waypoint_tolerance must be finite and >= 0, got {tolerance}")
    if waypoints is None:
        return []
    if _is_array(waypoints, Waypoint):
        rows = _rows("waypoints", waypoints, d, f"(n, {d}) positions")
        tol = Waypoint.tolerance if tolerance is None else float(tolerance)
        return [Waypoint(row, tol) for row in rows]
    out = []
    for n, w in enumerate(waypoints):
        if not isinstance(w, Waypoint):
            raise InvalidArgumentError(
                f"waypoints[{n}]: expected a Waypoint or an (n, {d}) array, got {type(w).__name__}"
            )
        pos = np.asarray(w.position, float)
        if pos.shape != (d,) or not np.isfinite(pos).all() or not w.tolerance >= 0:
            raise InvalidArgumentError(
                f"waypoints[{n}]: needs a finite ({d},) position and tolerance >= 0,"
                f" got {w.position} and {w.tolerance}"
            )
        out.append(Waypoint(pos, float(w.tolerance)))
    return out


def as_obstacles(obstacles: Sequence[Obstacle] | np.ndarray | None, d: int) -> list[Obstacle]:
    """Obstacles of dimension d from Obstacle objects or an (n, d + 1) array of centre, radius."""
    if obstacles is None:
        return []
    if _is_array(obstacles, Obstacle):
        rows = _rows("obstacles", obstacles, d + 1, f"(n, {d + 1}) centre and radius")
        if (rows[:, d] < 0).any():
            raise InvalidArgumentError("obstacles: a radius (last column) is negative")
        return [Obstacle(row[:d], float(row[d])) for row in rows]
    out = []
    for n, o in enumerate(obstacles):
        if not isinstance(o, Obstacle):
            raise InvalidArgumentError(
                f"obstacles[{n}]: expected an Obstacle or an (n, {d + 1}) array,"
                f" got {type(o).__name__}"
            )
        centre = np.asarray(o.centre, float)
        if (
            centre.shape != (d,)
            or not np.isfinite(centre).all()
            or not (np.isfinite(o.radius) and o.radius >= 0)
            or not (np.isfinite(o.margin) and o.margin >= 0)
        ):
            raise InvalidArgumentError(
                f"obstacles[{n}]: needs a finite ({d},) centre and radius, margin >= 0,"
                f" got {o.centre}, {o.radius}, {o.margin}"
            )
        out.append(Obstacle(centre, float(o.radius), float(o.margin)))
    return out


def _is_array(value: object, kind: type) -> bool:
    """True for array-like input (ndarray or nested numbers), False for a sequence of ``kind``."""
    if isinstance(value, np.ndarray):
        return True
    items = list(value)  # type: ignore[call-overload]
    return bool(items) and not any(isinstance(v, kind) for v in items)


def _rows(name: str, value: object, width: int, what: str) -> np.ndarray:
    """``value`` as a finite (n, width) float array; an empty input gives (0, width)."""
    try:
        rows = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError(
            f"{name}: expected {what}, got an array of another kind"
        ) from exc
    if rows.size == 0:
        return rows.reshape(0, width)
    if rows.ndim != 2 or rows.shape[1] != width:
        raise InvalidArgumentError(f"{name}: expected {what}, got shape {rows.shape}")
    if not np.isfinite(rows).all():
        raise InvalidArgumentError(f"{name}: contains NaN or inf")
    return rows


def as_constraints(
    waypoints: Sequence[Waypoint] | np.ndarray | None,
    obstacles: Sequence[Obstacle] | np.ndarray | None,
    d: int,
    waypoint_tolerance: float | None = None,
) -> tuple[list[Waypoint], list[Obstacle]]:
    """Validate the constraints of one task (``as_waypoints``, ``as_obstacles``)."""
    return as_waypoints(waypoints, d, waypoint_tolerance), as_obstacles(obstacles, d)


def spread_shift(steps: int, shifts: dict[int, np.ndarray]) -> np.ndarray:
    """A smooth displacement (steps, d) of a path that is ``shifts[l]`` at each pinned step l.

    The displacement is 0 at both ends (unless an end step is pinned) and blends between
    consecutive knots by the smoothstep h(u) = 3u² - 2u³ over the steps (normalised time), whose
    slope is 0 at every knot: the correction that pulls the path through a waypoint is spread
    over the whole stretch between its neighbouring knots instead of making a kink.
    """
    d = len(next(iter(shifts.values())))
    knots = {0: np.zeros(d), steps - 1: np.zeros(d), **shifts}
    order = sorted(knots)
    out = np.zeros((steps, d))
    out[order[0]] = knots[order[0]]
    for a, b in pairwise(order):
        u = np.linspace(0.0, 1.0, b - a + 1)[:, None]
        h = u * u * (3.0 - 2.0 * u)
        out[a : b + 1] = knots[a] * (1.0 - h) + knots[b] * h
    return out
