"""``tpi-logs plan`` end to end, as a user runs it: a new process, interpreter start included.

    python benchmarks/bench_plan.py [--task sample_logs/task_exp5_subj02.mcap] [--store S]
                                    [--repeat 5] [--space image world] [--baseline DIR]

Without ``--store``, the bundled demonstrations (``sample_logs/``) are ingested into a temporary
store first. The install is warm: the package's bytecode is compiled (as ``pip install`` does)
and one untimed ``plan`` fills numba's cache. Then, per space, ``tpi-logs plan --task TASK
--store S --out OUT --force --space SPACE`` runs ``--repeat`` times; printed per space, as JSON:
the median and best wall time, the median CPU time of the process (user + sys, which load
inflates less than wall time), and the stages ``plan`` reports (reading, matching, planning,
writing; wall, inside the process). ``tpi-logs --help`` is timed the same way. The load average
(``/proc/loadavg``) is printed before and after: on a shared machine, read the figures with it.
``--baseline DIR`` (a source tree of another version, e.g. ``git archive REV | tar -x -C DIR``)
times that version's ``plan`` the same way, run for run alternating with this one, and prints
the ratios: the comparison that the load cannot skew.
"""

from __future__ import annotations

import argparse
import compileall
import json
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STAGES = re.compile(r"time: reading ([\d.]+) s, matching ([\d.]+) s, planning ([\d.]+) s, "
                    r"writing ([\d.]+) s")  # fmt: skip


def load() -> str:
    """The 1, 5 and 15 minute load averages."""
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


def timed(command: list[str]) -> tuple[float, float, str]:
    """Wall and CPU seconds (user + sys) of one run of ``command``, and its stdout."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed:\n{done.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, done.stdout


def tpi_logs(tree: Path = ROOT) -> list[str]:
    """``tpi-logs`` of the source tree ``tree``: its package first on the path, and ``-P`` keeps
    the working directory off it (``-m`` would put it first, and with it another tree)."""
    return ["env", f"PYTHONPATH={tree}", sys.executable, "-P", "-m", "tpi_logs"]


def summary(runs: list[tuple[float, float, str]]) -> dict[str, float]:
    walls, cpus = [r[0] for r in runs], [r[1] for r in runs]
    out = {
        "wall_median_s": round(statistics.median(walls), 3),
        "wall_best_s": round(min(walls), 3),
        "cpu_median_s": round(statistics.median(cpus), 3),
    }
    stages = [STAGES.search(r[2]) for r in runs]
    if all(stages):
        for i, name in enumerate(("reading", "matching", "planning", "writing"), start=1):
            out[f"{name}_s"] = round(statistics.median(float(m[i]) for m in stages), 3)  # type: ignore[index]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", type=Path, default=ROOT / "sample_logs/task_exp5_subj02.mcap")
    parser.add_argument("--store", type=Path, help="an existing store (default: ingest samples)")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--space", nargs="+", default=["image", "world"])
    parser.add_argument("--baseline", type=Path, help="source tree of a version to compare")
    args = parser.parse_args()
    trees = [ROOT] if args.baseline is None else [ROOT, args.baseline.resolve()]
    for tree in trees:
        compileall.compile_dir(tree / "tpi_logs", quiet=1)  # a warm install has its bytecode
    cli = tpi_logs()
    with tempfile.TemporaryDirectory() as tmp:
        store = args.store
        if store is None:
            store = Path(tmp) / "store.sqlite"
            subprocess.run([*cli, "ingest", str(ROOT / "sample_logs"), "--store", str(store)],
                           check=True, capture_output=True)  # fmt: skip
        out = Path(tmp) / "planned.mcap"
        plans = {
            tree: [*tpi_logs(tree), "plan", "--task", str(args.task), "--store", str(store),
                   "--out", str(out), "--force"]
            for tree in trees
        }  # fmt: skip
        for plan in plans.values():
            timed(plan)  # untimed: numba's cache, the page cache
        print(json.dumps({"load_before": load(), "repeat": args.repeat}))
        help_runs = [timed([*cli, "--help"]) for _ in range(args.repeat)]
        print(json.dumps({"command": "tpi-logs --help", **summary(help_runs)}))
        for space in args.space:
            runs: dict[Path, list[tuple[float, float, str]]] = {tree: [] for tree in trees}
            for _ in range(args.repeat):
                for tree, plan in plans.items():
                    runs[tree].append(timed([*plan, "--space", space]))
            mine = summary(runs[ROOT])
            print(json.dumps({"command": "tpi-logs plan", "space": space, **mine}))
            if args.baseline is not None:
                base = summary(runs[trees[1]])
                print(json.dumps({"baseline": str(args.baseline), "space": space, **base}))
                ratios = {
                    f"{k}_ratio": round(base[k] / mine[k], 2)
                    for k in ("wall_median_s", "cpu_median_s")
                }
                print(json.dumps({"space": space, "baseline/this": ratios}))
        print(json.dumps({"load_after": load()}))


if __name__ == "__main__":
    main()
