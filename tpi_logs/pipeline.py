"""``tpi-logs demo``: the whole pipeline on one folder of logs, every result under one folder.

Ingest the demonstrations into a fresh store, plan a task log from another subject's template
(an experiment-5 task, with its waypoint, when there is one), save a rerun recording of that
plan and run the cross-validation with its report. A demonstration that a folder holds in several
formats (the bundled ``exp1_subj01`` as MCAP, ROS 1 and ROS 2 bag) becomes one template: ingest's
content hash does not depend on the format, so the copies are "already present".
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from tpi_logs.atomic import atomic_path
from tpi_logs.errors import OutputError, TpiError
from tpi_logs.ingest.paths import find_logs
from tpi_logs.ingest.run import INGESTED, PRESENT, Outcome, ingest_paths
from tpi_logs.store import TemplateStore, delete_store

STORE_NAME, RRD_NAME, EVALUATION_NAME, SAMPLES_NAME = (
    "templates.sqlite",
    "plan.rrd",
    "evaluation",
    "sample_logs",
)
BUNDLED_LOGS = Path(__file__).resolve().parent.parent / "sample_logs"
"""The sample logs that come with the project (10 demonstrations, 10 task logs, 2 bags)."""

Echo = Callable[[str], None]
Progress = Callable[[str, int, int], None]
"""``progress(step, done, total)``: how far a counted step is (total 0: not counted)."""


@dataclass
class DemoResult:
    """Every output of one demo run, and what ingest made of each log."""

    logs: Path  # the folder the logs were read from
    generated: bool  # it had no demonstration and task logs, so a small sample set was written
    store: Path
    outcomes: list[Outcome]
    task: Path
    planned: Path
    rrd: Path
    report: Path  # report.md
    evaluation_files: list[Path] = field(default_factory=list)

    @property
    def outputs(self) -> list[Path]:
        """Every file the run announced, in the order it announced them."""
        return [self.store, self.planned, self.rrd, self.report, *self.evaluation_files]


def demo_logs(folder: Path) -> tuple[list[Path], list[Path]]:
    """Demonstration logs (MCAP first) and task logs (``task_*``) under ``folder``."""
    found = find_logs([folder]) if folder.exists() else []
    tasks = [p for p in found if p.name.startswith("task_")]
    demos = [p for p in found if p not in tasks]
    return sorted(demos, key=lambda p: (p.suffix != ".mcap", p)), tasks


def write_demo_samples(folder: Path) -> None:
    """A small sample set: 2 demonstrations of each experiment and one task log (exp. 5)."""
    from tpi_logs.logs.formats import LogFormat
    from tpi_logs.sample.record import Job, sample_jobs, write_sample_set

    jobs = sample_jobs(range(1, 6), 2, LogFormat.MCAP, 0, False)
    write_sample_set(folder, [*jobs, Job(5, 3, LogFormat.MCAP, True, 0, True)])


def ingest_lines(outcomes: Sequence[Outcome], store: Path) -> list[str]:
    """What ingest did, honestly: templates made, then every log that did not make one, and why."""
    made = [o for o in outcomes if o.status == INGESTED]
    source = {o.id: o.path for o in made}
    lines = [f"ingested {len(made)} templates from {len(outcomes)} demonstration logs into {store}"]
    for o in outcomes:
        if o.status == PRESENT:
            lines.append(
                f"  already present: {o.path}: the same demonstration as {source.get(o.id, o.id)}"
            )
        elif o.status != INGESTED:  # failed, or skipped by ingest
            lines.append(f"  {o.status}: {o.path}: {o.reason}")
    return lines


def demo_task(tasks: Sequence[Path], store_path: Path) -> tuple[Path, str | None]:
    """The task to plan and the template to plan it from: not the task's own demonstration.

    The last experiment-5 task when there is one (it has a waypoint for IPA), else the last
    task; the template is the first stored one of the task's experiment by another subject
    (``None``: let selection choose among all templates).
    """
    from tpi_logs.ingest.build import log_kind

    labelled = [(path, log_kind(path)[1]) for path in tasks]
    waypoint = [(p, lab) for p, lab in labelled if lab is not None and lab.experiment == 5]
    task, labels = (waypoint or labelled)[-1]
    if labels is None:
        return task, None
    with TemplateStore(store_path, create=False) as store:
        others = [
            s.id for s in store.summaries(labels.experiment) if s.labels.subject != labels.subject
        ]
    return task, (others[0] if others else None)


MANIFEST = ".tpi-demo.json"
"""The names a demo run wrote into its folder: only these may a later ``--force`` run replace."""


def _manifest(out_dir: Path) -> set[str]:
    try:
        names = json.loads((out_dir / MANIFEST).read_text(encoding="utf-8"))["outputs"]
    except (OSError, ValueError, KeyError, TypeError):
        return set()
    return {str(n) for n in names} if isinstance(names, list) else set()


def check_demo_folder(out_dir: Path, outputs: Sequence[str], *, force: bool) -> None:
    """Refuse a non-empty ``out_dir`` without ``force``, and with it any output name that a
    previous demo (its :data:`MANIFEST`) did not write: the demo replaces only its own files."""
    try:
        present = {p.name for p in out_dir.iterdir()} if out_dir.is_dir() else set()
    except OSError as exc:
        raise OutputError(out_dir, f"cannot read the folder ({exc.strerror})") from None
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(out_dir, "is a file, not a folder; choose another --out")
    if not present:
        return
    if not force:
        raise OutputError(out_dir, "is not empty (use --force to write the demo into it)")
    ours = _manifest(out_dir)
    foreign = sorted(name for name in outputs if name in present and name not in ours)
    if foreign:
        raise OutputError(
            out_dir / foreign[0],
            "exists and was not written by a demo run; move it or choose another --out",
        )


def _write_manifest(out_dir: Path, outputs: Sequence[str]) -> None:
    names = sorted(_manifest(out_dir) | set(outputs))
    with atomic_path(out_dir / MANIFEST, overwrite=True) as tmp:
        tmp.write_text(json.dumps({"outputs": names}, indent=1) + "\n", encoding="utf-8")


def run_demo(
    out_dir: Path,
    logs: Path = BUNDLED_LOGS,
    *,
    force: bool = False,
    echo: Echo = print,
    progress: Progress | None = None,
) -> DemoResult:
    """Run the pipeline on ``logs`` (a small sample set if it has none) into ``out_dir``.

    Each step says what it starts before it runs (steps take seconds); ``progress(step, done,
    total)`` follows the logs of ingest and the cells of the cross-validation (``total`` 0: a
    step without a count, e.g. the report).

    A non-empty ``out_dir`` needs ``force``, and even then only what an earlier demo wrote there
    is replaced (a store, a log or a folder of the user's is refused, never deleted).
    """
    from tpi_logs.evaluation.command import evaluate
    from tpi_logs.evaluation.report import summary_lines
    from tpi_logs.planning import run_plan
    from tpi_logs.viewer import save_rrd
    from tpi_logs.viewer.review import plan_builder

    out_dir = Path(out_dir)
    demos, tasks = demo_logs(logs)
    generated = not demos or not tasks
    outputs = [STORE_NAME, RRD_NAME, EVALUATION_NAME]
    outputs += [SAMPLES_NAME] if generated else [f"{t.stem}.planned.mcap" for t in tasks]
    check_demo_folder(out_dir, outputs, force=force)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        _write_manifest(out_dir, outputs)
    except OSError as exc:
        raise TpiError(f"{out_dir}: cannot write there ({exc.strerror})") from None
    if generated:
        logs = out_dir / SAMPLES_NAME
        if logs.exists():  # written by an earlier demo (check_demo_folder)
            shutil.rmtree(logs)
        echo(f"no demonstration and task logs found: writing a small sample set into {logs}")
        write_demo_samples(logs)
        demos, tasks = demo_logs(logs)
    echo(f"{len(demos)} demonstration logs and {len(tasks)} task logs in {logs}")
    store = out_dir / STORE_NAME
    delete_store(store)  # a fresh store: the one an earlier demo made (check_demo_folder)
    echo(f"ingesting {len(demos)} demonstration logs …")
    outcomes = ingest_paths(
        demos,
        store,
        on_start=None if progress is None else lambda _, i, n: progress("ingest", i, n),
    )
    for line in ingest_lines(outcomes, store):
        echo(line)
    task, template = demo_task(tasks, store)
    out_path = out_dir / f"{task.stem}.planned.mcap"
    if out_path.name not in outputs:  # generated samples: the task is known only now
        _write_manifest(out_dir, [out_path.name])
    echo(f"planning {task} …")
    planned = run_plan(task, store, template_id=template, out_path=out_path, force=True)
    used = planned.plan.score.template
    echo(
        f"planned {task} from template {used.id} (experiment {used.labels.experiment}, subject "
        f"{used.labels.subject}) into {planned.out_path}"
    )
    echo("recording the planning for rerun …")
    rrd = save_rrd(out_dir / RRD_NAME, plan_builder(planned), overwrite=True)
    from tpi_logs.viewer.output import viewer_hint

    echo(f"rerun recording of the plan: {rrd}; {viewer_hint(planned.out_path, rrd)}")
    echo("cross-validating every template against every task …")
    done = evaluate(
        store,
        out_dir / EVALUATION_NAME,
        force=True,  # ours: check_demo_folder
        progress=None if progress is None else lambda i, n: progress("cross-validation", i, n),
        phase=None if progress is None else lambda words: progress(words, 0, 0),
    )
    for line in [*done.warnings, *summary_lines(done.summary)]:
        echo(f"  {line}")
    report = out_dir / "evaluation" / "report.md"
    echo(f"cross-validation report: {report} and report.html ({len(done.files)} files)")
    from tpi_logs.evaluation.baseline import dmp_available

    if not dmp_available():
        echo(
            "note: the report has no DMP baseline column: movement_primitives is not installed "
            "(pip install -e '.[bench]' adds it; then run tpi-logs demo again)"
        )
    return DemoResult(
        logs, generated, store, outcomes, task, planned.out_path, rrd, report, done.files
    )
