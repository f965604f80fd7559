"""Iterative Plan Adjustment (paper, IV-C): waypoints to pass and, beyond the paper, obstacles.

After a route is planned, each constraint is checked on the designated marker's route (the hand,
the last marker, by default). A missed waypoint turns the route step nearest to it into a new
control pair: (that step's template point → the waypoint). A route step inside an obstacle's
disc/sphere grown by its margin is pushed out the same way, as the paper suggests: the deepest
offending step is paired with the point on the grown boundary straight out from the centre, plus a
clearance of one cloud radius so that the routed point, which may sit up to ρ from the warped one,
stays outside too. The caller re-warps with the extra pairs and repeats (``plan.imitate_batch``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tpi_logs.errors import TpiError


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


def as_constraints(
    waypoints: Sequence[Waypoint] | None, obstacles: Sequence[Obstacle] | None, d: int
) -> tuple[list[Waypoint], list[Obstacle]]:
    """Validate the constraints of one task: positions of dimension d, finite, sizes >= 0."""
    wps = [Waypoint(np.asarray(w.position, float), float(w.tolerance)) for w in waypoints or ()]
    obs = [
        Obstacle(np.asarray(o.centre, float), float(o.radius), float(o.margin))
        for o in obstacles or ()
    ]
    for w in wps:
        if w.position.shape != (d,) or not np.isfinite(w.position).all() or not w.tolerance >= 0:
            raise TpiError(f"waypoint {w.position}: needs a finite ({d},) position, tolerance >= 0")
    for o in obs:
        if o.centre.shape != (d,) or not np.isfinite(o.centre).all() or not o.radius >= 0:
            raise TpiError(f"obstacle {o.centre}: needs a finite ({d},) centre, radius >= 0")
    return wps, obs
