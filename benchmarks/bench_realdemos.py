"""Recorded demonstrations: ``imitate`` against DMP, ``imitate_fused`` against ProMP (not a test).

The protocol of ``../shared/realdemos/README.md``, on every set there (two 3-D reaching sets, ten
LASA handwriting shapes): for every ordered pair (template demo i, task demo j ≠ i) the task scene
is demo j's start, goal and a rigid object of three more points at the goal; ``imitate`` plans
from demo i, DMP (one-shot, 50 weights per dimension) imitates demo i and is run open loop to
demo j's start and goal; ``imitate_fused`` plans from all demos but j (with its defaults, and
with ``align="arc", bending=True``), ProMP (20 weights per
dimension) is trained on all demos but j and conditioned on start, goal and via point (10 mm
standard deviation). The waypoint, where a set has one, is demo j's via point, to be met within
2 mm (DMP does not see it; ProMP is conditioned on it). Scores: plan and demo j resampled by
cubic spline to 200 samples over arc length (shape) and over time (shape and timing); MSD, R²
(eq 14) and APD (eq 12) as in the paper, in mm² and mm. µs per plan is the median wall time of
one call (the imitate timings exclude the route kernel's first-call JIT compile).

Prints a Markdown table per set and ends with the line
``realdemos: worst imitate/DMP <x>, worst fused/ProMP <y>, max waypoint miss <z> mm``, where x
and y are the largest ratios of mean arc-length MSD over the sets.

    python benchmarks/bench_realdemos.py [--data ../shared/realdemos] [--pairs N] [--sets a,b]
        [--option name=value ...] [--cache DIR]

``--pairs N`` uses N evenly spread ordered pairs per set (default 20; ``--pairs 0`` is the full
protocol); the time is almost all the peers' (ProMP's EM fit above all).
The fused plans and ProMP run for every task demo those pairs touch. ``--option name=value``
(repeatable) passes an option to ``imitate`` and ``imitate_fused`` (e.g. ``displacement=blend``,
``adjust=spread``, ``lam=10``); ``--cache DIR`` keeps the peers' plans there as ``.npy`` files
per (set, pair) and reuses them, so that trying an option re-runs only our planner (the peers'
µs per plan are then those of the runs that filled the cache, or 0 for loaded ones);
``--fused-option name=value`` is for ``imitate_fused`` alone (e.g. ``conditioned=1``).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tpi_logs.imitation.fuse import imitate_fused
from tpi_logs.imitation.plan import imitate
from tpi_logs.metrics import equal_length_metrics
from tpi_logs.resample import resample

SAMPLES = 200  # score resolution (README protocol)
PROMP_STEPS = 100  # ProMP training resolution (normalised time)
SHAPED = "imitate_fused arclength+bending"
SHAPED_OPTIONS = {"align": "arc", "bending": True}  # fusion's options for one space
DATA = Path(__file__).resolve().parent.parent.parent / "shared" / "realdemos"


@dataclass(frozen=True)
class DemoSet:
    """One recorded set: demos (T_i, d), seconds per sample, via sample per demo (-1: none)."""

    name: str
    demos: list[np.ndarray]
    dt: float
    via: np.ndarray

    @property
    def dim(self) -> int:
        return self.demos[0].shape[1]

    @property
    def mm(self) -> float:
        """Millimetres per path unit: 3-D sets are in metres, LASA in mm."""
        return 1000.0 if self.dim == 3 else 1.0

    @property
    def has_via(self) -> bool:
        return bool((self.via >= 0).all())


@dataclass
class Scores:
    """Per-pair scores of one method (mm², mm, dimensionless) and its call times (s)."""

    arc: list[float] = field(default_factory=list)
    time: list[float] = field(default_factory=list)
    r2: list[float] = field(default_factory=list)
    apd: list[float] = field(default_factory=list)
    miss: list[float] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)

    def add(self, plan: np.ndarray, human: np.ndarray, mm: float, via: np.ndarray | None) -> None:
        plan, human = plan * mm, human * mm
        arc = equal_length_metrics(
            resample(plan, SAMPLES, basis="arc"), resample(human, SAMPLES, basis="arc")
        )
        timed = equal_length_metrics(resample(plan, SAMPLES), resample(human, SAMPLES))
        self.arc.append(arc.msd)
        self.time.append(timed.msd)
        self.r2.append(arc.r2)
        self.apd.append(arc.apd)
        if via is not None:
            self.miss.append(float(np.linalg.norm(plan - via * mm, axis=1).min()))


def load(folder: Path) -> list[DemoSet]:
    """Every ``*.npz`` set of the folder, 3-D sets first, then LASA by name."""
    sets = []
    for file in sorted(folder.glob("*.npz"), key=lambda f: (f.name.startswith("lasa"), f.name)):
        with np.load(file) as data:
            demos = [
                np.asarray(data[k], float) for k in sorted(data.files) if k.startswith("demo_")
            ]
            sets.append(DemoSet(file.stem, demos, float(data["dt"]), np.asarray(data["via_index"])))
    return sets


def control_points(demo: np.ndarray, mm: float) -> np.ndarray:
    """Start, goal and a rigid object at the goal: + 5 cm (3-D) or 5 mm (2-D) along each axis."""
    d = demo.shape[1]
    offset = 0.05 if d == 3 else 5.0
    goal = demo[-1]
    return np.vstack([demo[0], goal, goal + offset * np.eye(d)])


def planner_options(demo_set: DemoSet) -> dict:
    """Cloud radius and grid of the protocol: 2 mm on 1 mm in 3-D, 0.25 mm on 0.125 mm for LASA."""
    if demo_set.dim == 3:
        return {"radius": 0.002, "grid": 0.001}
    return {"radius": 0.25, "grid": 0.125}


def pairs(n: int, limit: int | None) -> list[tuple[int, int]]:
    """Ordered pairs (i, j), i ≠ j; ``limit`` evenly spread ones when given."""
    every = [(i, j) for i in range(n) for j in range(n) if i != j]
    if limit is None or limit >= len(every):
        return every
    pick = np.linspace(0, len(every) - 1, limit).round().astype(int)
    return [every[k] for k in pick]


def waypoint_of(demo_set: DemoSet, j: int):
    """Demo j's via point and the imitate keyword arguments that ask for it (2 mm)."""
    if not demo_set.has_via:
        return None, {}
    via = demo_set.demos[j][demo_set.via[j]]
    return via, {"waypoints": via[None], "waypoint_tolerance": 2.0 / demo_set.mm}


def dmp_plan(template: np.ndarray, dt: float, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """movement_primitives' DMP as the README fixes it: imitate, configure, open loop."""
    from movement_primitives.dmp import DMP

    T = len(template)
    dmp = DMP(template.shape[1], execution_time=(T - 1) * dt, dt=dt, n_weights_per_dim=50)
    dmp.imitate(np.arange(T) * dt, template)
    dmp.configure(start_y=start, goal_y=goal)
    return dmp.open_loop()[1]


def promp_plan(demo_set: DemoSet, j: int) -> np.ndarray:
    """ProMP on all demos but j (100 normalised-time steps), conditioned on start, goal, via."""
    from movement_primitives.promp import ProMP

    others = [k for k in range(len(demo_set.demos)) if k != j]
    t = np.linspace(0.0, 1.0, PROMP_STEPS)
    Y = np.stack([resample(demo_set.demos[k], PROMP_STEPS) for k in others])
    promp = ProMP(demo_set.dim, n_weights_per_dim=20)
    promp.imitate(np.tile(t, (len(others), 1)), Y)
    cov = np.eye(demo_set.dim) * (10.0 / demo_set.mm) ** 2
    demo = demo_set.demos[j]
    promp = promp.condition_position(demo[0], cov, t=0.0, t_max=1.0)
    promp = promp.condition_position(demo[-1], cov, t=1.0, t_max=1.0)
    if demo_set.has_via:
        when = float(np.mean([demo_set.via[k] / (len(demo_set.demos[k]) - 1) for k in others]))
        promp = promp.condition_position(demo[demo_set.via[j]], cov, t=when, t_max=1.0)
    return promp.mean_trajectory(t)


def timed(run):
    """(result, seconds) of one call."""
    start = time.perf_counter()
    out = run()
    return out, time.perf_counter() - start


def cached(cache: Path | None, name: str, run):
    """(result, seconds) of ``run``, or the stored result of an earlier run under ``cache``."""
    if cache is None:
        return timed(run)
    file = cache / f"{name}.npy"
    if file.exists():
        return np.load(file), 0.0
    out, seconds = timed(run)
    cache.mkdir(parents=True, exist_ok=True)
    part = cache / f".{name}.{time.time_ns()}.npy"
    np.save(part, out)
    part.replace(file)
    return out, seconds


def run_set(
    demo_set: DemoSet,
    limit: int | None,
    options: dict | None = None,
    cache: Path | None = None,
    fused_options: dict | None = None,
) -> dict[str, Scores]:
    """Score the four methods on one set; ``options`` go to imitate and imitate_fused,
    ``fused_options`` to imitate_fused only.

    ``cache``: a folder for the peers' plans (``cached``).
    """
    options = {**planner_options(demo_set), **(options or {})}
    fused_options = {**options, **(fused_options or {})}
    demos, mm = demo_set.demos, demo_set.mm
    ctrl = [control_points(x, mm) for x in demos]
    scores = {name: Scores() for name in ("imitate", "DMP", "imitate_fused", SHAPED, "ProMP")}
    chosen = pairs(len(demos), limit)
    for i, j in chosen:
        via, wp = waypoint_of(demo_set, j)
        plan, s = timed(lambda: imitate(demos[i], ctrl[i], ctrl[j], **wp, **options).path)  # noqa: B023
        scores["imitate"].add(plan, demos[j], mm, via)
        scores["imitate"].seconds.append(s)
        plan, s = cached(
            cache,
            f"{demo_set.name}-dmp-{i}-{j}",
            lambda: dmp_plan(demos[i], demo_set.dt, demos[j][0], demos[j][-1]),  # noqa: B023
        )
        scores["DMP"].add(plan, demos[j], mm, via)
        scores["DMP"].seconds.append(s)
    for j in sorted({j for _, j in chosen}):
        via, wp = waypoint_of(demo_set, j)
        items = [(demos[i], ctrl[i]) for i in range(len(demos)) if i != j]
        plan, s = timed(lambda: imitate_fused(items, ctrl[j], **wp, **fused_options).path)  # noqa: B023
        scores["imitate_fused"].add(plan, demos[j], mm, via)
        scores["imitate_fused"].seconds.append(s)
        shaped = {**fused_options, **SHAPED_OPTIONS}
        plan, s = timed(lambda: imitate_fused(items, ctrl[j], **wp, **shaped).path)  # noqa: B023
        scores[SHAPED].add(plan, demos[j], mm, via)
        scores[SHAPED].seconds.append(s)
        plan, s = cached(cache, f"{demo_set.name}-promp-{j}", lambda: promp_plan(demo_set, j))  # noqa: B023
        scores["ProMP"].add(plan, demos[j], mm, via)
        scores["ProMP"].seconds.append(s)
    return scores


def ratio(ours: Scores, peer: Scores, key: str) -> float:
    """Mean of ours over mean of the peer's ``key`` scores."""
    return float(np.mean(getattr(ours, key)) / np.mean(getattr(peer, key)))


def table(demo_set: DemoSet, scores: dict[str, Scores]) -> str:
    """The Markdown table of one set."""
    n = len(scores["imitate"].arc)
    lines = [
        f"### {demo_set.name} ({len(demo_set.demos)} demos, {n} pairs, d = {demo_set.dim})",
        "",
        "| method | arc MSD mm² | time MSD mm² | R² | APD mm | waypoint miss mm (max) "
        "| µs per plan |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, sc in scores.items():
        miss = f"{max(sc.miss):.2f}" if sc.miss else "–"
        lines.append(
            f"| {name} | {np.mean(sc.arc):.3g} | {np.mean(sc.time):.3g} | {np.mean(sc.r2):.3f} "
            f"| {np.mean(sc.apd):.3g} | {miss} | {statistics.median(sc.seconds) * 1e6:.0f} |"
        )
    ours, dmp = scores["imitate"], scores["DMP"]
    better = np.mean(np.array(ours.arc) <= np.array(dmp.arc))
    lines += [
        "",
        f"imitate/DMP arc {ratio(ours, dmp, 'arc'):.2f}, time {ratio(ours, dmp, 'time'):.2f} "
        f"({better:.0%} of pairs ≤ DMP on arc); "
        f"fused/ProMP arc {ratio(scores['imitate_fused'], scores['ProMP'], 'arc'):.2f}, "
        f"time {ratio(scores['imitate_fused'], scores['ProMP'], 'time'):.2f}; "
        f"{SHAPED}/ProMP arc {ratio(scores[SHAPED], scores['ProMP'], 'arc'):.2f}, "
        f"time {ratio(scores[SHAPED], scores['ProMP'], 'time'):.2f}",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DATA, help="folder of the recorded sets")
    parser.add_argument(
        "--pairs", type=int, default=20, help="ordered pairs per set, evenly spread (0: all)"
    )
    parser.add_argument("--sets", default="", help="comma-separated set names (all)")
    parser.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="an option for imitate and imitate_fused (repeatable; numbers are parsed)",
    )
    parser.add_argument(
        "--fused-option",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="an option for imitate_fused only (repeatable), e.g. conditioned=1",
    )
    parser.add_argument("--cache", type=Path, help="folder to keep and reuse the peers' plans")
    args = parser.parse_args(argv)
    options = dict(_option(text) for text in args.option)
    fused = dict(_option(text) for text in args.fused_option)
    if not args.data.is_dir() or not any(args.data.glob("*.npz")):
        print(f"realdemos: skipped, no recorded sets in {args.data} (pass --data FOLDER)")
        return 0
    sets = load(args.data)
    if args.sets:
        wanted = set(args.sets.split(","))
        sets = [s for s in sets if s.name in wanted]
    # one warm-up plan so the route kernel's JIT compile is not timed
    first = sets[0]
    ctrl = control_points(first.demos[0], first.mm)
    imitate(first.demos[0], ctrl, ctrl, **planner_options(first))
    worst_dmp = worst_promp = worst_shaped = miss = 0.0
    for demo_set in sets:
        scores = run_set(demo_set, args.pairs or None, options, args.cache, fused)
        print(table(demo_set, scores), flush=True)
        worst_dmp = max(worst_dmp, ratio(scores["imitate"], scores["DMP"], "arc"))
        worst_promp = max(worst_promp, ratio(scores["imitate_fused"], scores["ProMP"], "arc"))
        worst_shaped = max(worst_shaped, ratio(scores[SHAPED], scores["ProMP"], "arc"))
        miss = max([miss, *scores["imitate"].miss, *scores["imitate_fused"].miss])
    if options or fused:
        print(
            "realdemos: options "
            + " ".join(f"{k}={v}" for k, v in options.items())
            + "".join(f" fused {k}={v}" for k, v in fused.items())
        )
    print(f"realdemos: worst {SHAPED}/ProMP {worst_shaped:.2f}")
    print(
        f"realdemos: worst imitate/DMP {worst_dmp:.2f}, worst fused/ProMP {worst_promp:.2f}, "
        f"max waypoint miss {miss:.2f} mm"
    )
    return 0


def _option(text: str) -> tuple[str, object]:
    """``name=value`` → (name, value), the value an int or float when it reads as one."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise SystemExit(f"bench_realdemos: --option {text!r} is not NAME=VALUE")
    for kind in (int, float):
        try:
            return name, kind(value)
        except ValueError:
            pass
    return name, value


if __name__ == "__main__":
    sys.exit(main())
