"""Time ``tpi_logs.imitate`` against two peers on the same paths (not a test; run it by hand).

Peers: (a) scipy's ``RBFInterpolator(kernel="thin_plate_spline")`` warp plus a plain-Python
dynamic programme over the same candidate clouds; (b) movement_primitives' ``DMP``: imitate the
template path, then run open loop to the task's start and goal. Cases: 2-D paper-like (p = 80,
k = 8, ρ = 2 px on a 1 px grid) and 3-D (p = 500, k = 6, ρ = 2 mm on a 1 mm grid), and the batched
form on 11,250 2-D cases (75 × 75 templates × tasks, both cameras). Prints median µs per plan and
ratios; the last line is ``imitate vs DMP speedup: <x>`` (2-D, single plans). Every timing follows
a warm-up call, so the route kernel's numba JIT compile (or its load from numba's on-disk cache)
is excluded; the first call of the process is timed and printed separately.

    python benchmarks/bench_imitate.py [--repeats 30]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np
from movement_primitives.dmp import DMP
from scipy.interpolate import RBFInterpolator

from tpi_logs import imitate, imitate_batch
from tpi_logs.imitation.cloud import candidate_cloud
from tpi_logs.imitation.route import dp_kernel

RATE = 20.0  # Hz, the sample world's frame rate


def median_us(run: Callable[[], object], repeats: int) -> float:
    """Median wall time of ``run`` in microseconds, after one warm-up call."""
    run()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e6


def case(seed: int, p: int, k: int, d: int, unit: float) -> tuple[np.ndarray, ...]:
    """A reaching path (p, d), its control points (k, d) and a moved, rotated task's points."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, p)[:, None]
    start = rng.uniform(20, 80, d) * unit
    goal = rng.uniform(200, 280, d) * unit
    bow = np.zeros(d)
    bow[1] = rng.uniform(-60, 60) * unit
    path = start + t * (goal - start) + np.sin(np.pi * t) * bow
    points = np.vstack([path[0], path[-1], rng.uniform(0, 300, (k - 2, d)) * unit])
    angle = rng.uniform(-0.3, 0.3)
    rot = np.eye(d)
    rot[:2, :2] = [[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]]
    centre = points.mean(0)
    task = (points - centre) @ rot.T * rng.uniform(0.9, 1.1) + centre
    task += rng.normal(0, 3, task.shape) * unit + rng.uniform(-20, 20, d) * unit
    return path, points, task


def peer_rbf_python_dp(path, points, task, radius: float, grid: float) -> float:
    """scipy TPS warp, then candidates and the eq (9) DP in plain Python; returns the cost."""
    mapped = RBFInterpolator(points, task, kernel="thin_plate_spline")(path)
    cloud = candidate_cloud(mapped, radius, grid)
    cands = [
        [tuple(q) for q in pts[ok]] for pts, ok in zip(cloud.points(), cloud.valid, strict=True)
    ]
    start = tuple(mapped[0])
    cost = {q: sum((a - b) ** 2 for a, b in zip(q, start, strict=True)) for q in cands[1]}
    for step in range(2, len(cands)):
        cost = {
            q: min(
                c + sum((a - b) ** 2 for a, b in zip(q, r, strict=True)) for r, c in cost.items()
            )
            for q in cands[step]
        }
    return min(cost.values())


def peer_dmp(path, task) -> np.ndarray:
    """DMP imitating the template path, run open loop from the task start to the task goal."""
    p, d = path.shape
    duration = (p - 1) / RATE
    dmp = DMP(n_dims=d, execution_time=duration, dt=1 / RATE, n_weights_per_dim=10)
    dmp.imitate(np.linspace(0.0, duration, p), path)
    dmp.configure(start_y=task[0], goal_y=task[1])
    return dmp.open_loop()[1]


def single(name: str, p: int, k: int, d: int, unit: float, repeats: int) -> dict[str, float]:
    path, points, task = case(1, p, k, d, unit)
    radius, grid = 2 * unit, unit
    plan = imitate(path, points, task, radius=radius, grid=grid)
    peer_cost = peer_rbf_python_dp(path, points, task, radius, grid)
    ours = median_us(lambda: imitate(path, points, task, radius=radius, grid=grid), repeats)
    rbf = median_us(
        lambda: peer_rbf_python_dp(path, points, task, radius, grid), max(3, repeats // 5)
    )
    dmp = median_us(lambda: peer_dmp(path, task), max(3, repeats // 3))
    print(f"{name}: p={p} k={k} rho={radius:g} grid={grid:g}")
    print(f"  route cost: imitate {float(plan.cost):.6g}, RBF + Python DP {peer_cost:.6g}")
    print(f"  imitate              {ours:12.0f} us/plan")
    print(f"  RBF + Python DP      {rbf:12.0f} us/plan   ({rbf / ours:.1f}x imitate)")
    print(f"  DMP                  {dmp:12.0f} us/plan   ({dmp / ours:.1f}x imitate)")
    return {"imitate": ours, "rbf": rbf, "dmp": dmp}


def batch(dmp_us: float) -> None:
    """75 templates × 75 tasks × 2 cameras through ``imitate_batch`` in one call."""
    rng = np.random.default_rng(7)
    templates = [case(100 + i, int(rng.integers(70, 91)), 8, 2, 1.0) for i in range(75)]
    tasks = [case(500 + j, 80, 8, 2, 1.0)[2] for j in range(150)]  # 75 per camera
    paths, sources, targets = [], [], []
    for camera in range(2):
        for path, points, _ in templates:
            for j in range(75):
                paths.append(path)
                sources.append(points)
                targets.append(tasks[75 * camera + j])
    total = median_us(lambda: imitate_batch(paths, sources, targets), 3) * 1e-6
    per_plan = total / len(paths) * 1e6
    print(f"batch: {len(paths)} 2-D plans in {total:.3f} s (median of 3) = {per_plan:.1f} us/plan")
    print(f"  DMP per plan / batched per plan: {dmp_us / per_plan:.1f}x")


def first_call() -> None:
    """Time the process's first ``imitate``: numba compiles the route kernels or loads them."""
    path, points, task = case(1, 80, 8, 2, 1.0)
    start = time.perf_counter()
    imitate(path, points, task)
    took = time.perf_counter() - start
    stats = dp_kernel.stats
    how = "loaded from the cache" if stats.cache_hits else "JIT compiled (cache empty or stale)"
    print(f"first imitate call: {took:.2f} s, route kernel {how}; excluded from the timings")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()
    first_call()
    two = single("2-D", 80, 8, 2, 1.0, args.repeats)
    single("3-D", 500, 6, 3, 0.001, max(5, args.repeats // 3))
    batch(two["dmp"])
    print(f"imitate vs DMP speedup: {two['dmp'] / two['imitate']:.1f}")


if __name__ == "__main__":
    main()
