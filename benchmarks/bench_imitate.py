"""Time ``tpi_logs.imitate`` against two peers on the same paths (not a test; run it by hand).

Peers: (a) scipy's ``RBFInterpolator(kernel="thin_plate_spline")`` warp plus a plain-Python
dynamic programme over the same candidate clouds; (b) movement_primitives' ``DMP``: imitate the
template path, then run open loop to the task's start and goal. Cases: 2-D paper-like (p = 80,
k = 8, ρ = 2 px on a 1 px grid) and 3-D (p = 500, k = 6, ρ = 2 mm on a 1 mm grid), and the batched
form on 11,250 2-D cases (75 × 75 templates × tasks, both cameras). Single plans are timed after
the compiled kernels are ready (``tpi_logs.compiled.ready``), as medians of repeats; the first
plan after a fresh install is timed in a fresh process with an empty numba cache
(``NUMBA_CACHE_DIR`` a new folder), from ``import tpi_logs`` to the returned plan, with the time
until its kernels were compiled in the background. The load average (``os.getloadavg``, as
``uptime``) is printed at the start and the end; wall times come with CPU times (all threads of
the process: the batch plans on two), which load inflates less; the summary ends with the four
figures and ``imitate vs DMP speedup: <x>`` (2-D, single plans).

    python benchmarks/bench_imitate.py [--repeats 30]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import numpy as np
from movement_primitives.dmp import DMP
from scipy.interpolate import RBFInterpolator

from tpi_logs import imitate, imitate_batch
from tpi_logs.compiled import ready
from tpi_logs.imitation.cloud import candidate_cloud

RATE = 20.0  # Hz, the sample world's frame rate


def median_us(run: Callable[[], object], repeats: int) -> float:
    """Median wall time of ``run`` in microseconds, after one warm-up call."""
    return timed_us(run, repeats)[0]


def timed_us(run: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Median wall time and median CPU time (``time.process_time``: every thread of the
    process) of ``run`` in microseconds, after one warm-up call. CPU time is what a loaded
    machine inflates least."""
    run()
    walls, cpus = [], []
    for _ in range(repeats):
        cpu, start = time.process_time(), time.perf_counter()
        run()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    return statistics.median(walls) * 1e6, statistics.median(cpus) * 1e6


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
    lattice = imitate(path, points, task, radius=radius, grid=grid, refine="lattice")
    peer_cost = peer_rbf_python_dp(path, points, task, radius, grid)
    ours, ours_cpu = timed_us(
        lambda: imitate(path, points, task, radius=radius, grid=grid), repeats
    )
    rbf = median_us(
        lambda: peer_rbf_python_dp(path, points, task, radius, grid), max(3, repeats // 5)
    )
    dmp, dmp_cpu = timed_us(lambda: peer_dmp(path, task), max(3, repeats // 3))
    print(f"{name}: p={p} k={k} rho={radius:g} grid={grid:g}")
    print(  # the lattice route's cost (the default taut path's energy is lower)
        f"  route cost: imitate (refine='lattice') {float(lattice.cost):.6g},"
        f" RBF + Python DP {peer_cost:.6g}"
    )
    print(f"  imitate              {ours:12.0f} us/plan   (CPU {ours_cpu:.0f} us)")
    print(f"  RBF + Python DP      {rbf:12.0f} us/plan   ({rbf / ours:.1f}x imitate)")
    print(
        f"  DMP                  {dmp:12.0f} us/plan   ({dmp / ours:.1f}x imitate;"
        f" CPU {dmp_cpu:.0f} us, {dmp_cpu / ours_cpu:.1f}x)"
    )
    return {"imitate": ours, "rbf": rbf, "dmp": dmp, "imitate_cpu": ours_cpu, "dmp_cpu": dmp_cpu}


def batch(dmp_us: float) -> tuple[float, float]:
    """75 templates × 75 tasks × 2 cameras through ``imitate_batch`` in one call (each
    template's arrays passed for its 75 tasks, as a study's row); wall and CPU seconds."""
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
    total, cpu = (t * 1e-6 for t in timed_us(lambda: imitate_batch(paths, sources, targets), 3))
    per_plan = total / len(paths) * 1e6
    print(
        f"batch: {len(paths)} 2-D plans in {total:.3f} s (median of 3) = {per_plan:.1f} us/plan;"
        f" CPU {cpu:.3f} s (all threads)"
    )
    print(f"  DMP per plan / batched per plan: {dmp_us / per_plan:.1f}x")
    return total, cpu


FIRST = """
import json, time
start = time.perf_counter()
import numpy as np
from tpi_logs import imitate
from tpi_logs.compiled import ready
path, points, task = (np.array(a) for a in json.loads(input()))
imitate(path, points, task)
first = time.perf_counter() - start
ready(wait=True)
print(json.dumps([first, time.perf_counter() - start]))
"""


def first_call() -> tuple[float, float]:
    """The first plan of a fresh process with an empty numba cache: seconds from ``import
    tpi_logs`` to the plan, and until the kernels were compiled (in the background)."""
    path, points, task = case(1, 80, 8, 2, 1.0)
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run(
            [sys.executable, "-c", FIRST],
            input=json.dumps([path.tolist(), points.tolist(), task.tolist()]),
            capture_output=True,
            text=True,
            env=env,
            check=True,
        )
    first, compiled = json.loads(out.stdout.splitlines()[-1])
    print(
        f"first imitate, fresh process, empty numba cache: {first:.2f} s from import tpi_logs"
        f" to the plan; kernels compiled in the background after {compiled:.2f} s"
    )
    return first, compiled


def load() -> str:
    """The load average over 1, 5 and 15 minutes, as ``uptime`` prints it."""
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()
    print(f"load average at start: {load()}")
    first, compiled = first_call()
    ready(wait=True)  # this process's kernels (from the on-disk cache when it is warm)
    two = single("2-D", 80, 8, 2, 1.0, args.repeats)
    three = single("3-D", 500, 6, 3, 0.001, max(5, args.repeats // 3))
    total, cpu = batch(two["dmp"])
    print(f"load average at end: {load()}")
    print("summary (targets of issue 14 in brackets):")
    for name, res in (("2-D", two), ("3-D", three)):
        print(
            f"  {name} single plan: {res['imitate']:.0f} us, DMP {res['dmp']:.0f} us:"
            f" {res['dmp'] / res['imitate']:.1f}x DMP [>= 40x]"
            f" (CPU {res['imitate_cpu']:.0f} us vs {res['dmp_cpu']:.0f} us:"
            f" {res['dmp_cpu'] / res['imitate_cpu']:.1f}x)"
        )
    print(f"  11,250 batched 2-D plans: {total:.3f} s [<= 0.25 s] (CPU {cpu:.3f} s)")
    print(f"  first plan after a fresh install: {first:.2f} s [<= 2 s] (kernels: {compiled:.1f} s)")
    print(f"imitate vs DMP speedup: {two['dmp'] / two['imitate']:.1f}")


if __name__ == "__main__":
    main()
