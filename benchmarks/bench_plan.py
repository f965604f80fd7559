"""Time of one ``plan`` call end to end, split into reading, matching, planning and writing.

    python benchmarks/bench_plan.py [--templates 4] [--repeat 3] [--space image|world]

Writes sample demonstrations of experiments 1 and 5 (subjects 1..N/2) into a temporary folder,
ingests them into a new store, and plans subject 9's experiment-5 task log (MCAP) ``--repeat``
times with ``run_plan`` (the code behind ``tpi-logs plan``). Prints the median of each stage
(reading = store and task log, matching = scoring every template, planning = imitation of the
chosen template, writing = the planned log) and the whole call, as JSON.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from tpi_logs.ingest.run import ingest_paths
from tpi_logs.planning import PlanOptions, run_plan
from tpi_logs.sample.record import log_name, write_log
from tpi_logs.sample.world import make_demonstration


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--templates", type=int, default=4, help="templates in the store")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--space", default="image")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        demos = []
        for n in range(args.templates):
            experiment, subject = (1, 5)[n % 2], 1 + n // 2
            demo = make_demonstration(experiment, subject)
            demos.append(write_log(root / log_name(experiment, subject, "mcap"), demo, "mcap"))
        store = root / "store.sqlite"
        ingest_paths(demos, store)
        task = write_log(root / "task.mcap", make_demonstration(5, 9), "mcap", task=True)
        runs = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            done = run_plan(task, store, PlanOptions(space=args.space), force=True)
            runs.append({**done.timings, "total": time.perf_counter() - start})
        result = {
            "templates": args.templates,
            "space": args.space,
            "steps": len(done.plan.stamps),
            **{k: round(statistics.median(r[k] for r in runs), 4) for k in runs[0]},
        }
        print(json.dumps(result))


if __name__ == "__main__":
    main()
