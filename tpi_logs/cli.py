"""The ``tpi-logs`` command line: it parses arguments and calls the library, nothing more."""

import atexit
import functools
import inspect
import json
import os
import sqlite3
import sys
import threading
import typing
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from tpi_logs import __version__
from tpi_logs.atomic import check_output
from tpi_logs.choices import MARKER_SOURCES, ROUTES, SPACES, check
from tpi_logs.cli_values import light_values
from tpi_logs.errors import InvalidArgumentError, LogError, TpiError

if TYPE_CHECKING:  # the commands import what they use: `--help` loads neither numpy nor rich
    from tpi_logs.ingest.config import IngestConfig
    from tpi_logs.store import TemplateStore


def default_store_path() -> Path:
    """The store of ``--store`` when it is not given (see ``tpi_logs.store``)."""
    from tpi_logs.store import default_store_path as default

    return default()


app = typer.Typer(
    name="tpi-logs",
    help="Template path imitation on recorded stereo logs (MCAP, ROS 1 and ROS 2 bags).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"tpi-logs {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Template path imitation on recorded stereo logs (MCAP, ROS 1 and ROS 2 bags)."""


templates_app = typer.Typer(
    help="Inspect and remove stored templates.", no_args_is_help=True, add_completion=False
)
app.add_typer(templates_app, name="templates")

StoreOption = Annotated[
    Path | None,
    typer.Option(
        "--store",
        help="Template store file (default: $TPI_LOGS_STORE, else "
        "$XDG_DATA_HOME/tpi-logs/templates.sqlite).",
        show_default=False,
    ),
]
JsonOption = Annotated[bool, typer.Option("--json", help="Print JSON for scripts.")]

ConfigOption = Annotated[
    Path | None,
    typer.Option("--config", help="Log config file (TOML): topics, colours, pairing, calibration."),
]
LeftOption = Annotated[
    str | None, typer.Option("--left", metavar="TOPIC", help="Left camera image topic.")
]
RightOption = Annotated[
    str | None, typer.Option("--right", metavar="TOPIC", help="Right camera image topic.")
]
CalibrationOption = Annotated[
    list[Path] | None,
    typer.Option(
        "--calibration",
        metavar="FILE",
        help="Calibration instead of CameraInfo: a Kalibr camchain, or a ROS camera YAML per "
        "camera (repeat: left, then right).",
    ),
]
MarkersOption = Annotated[
    str,
    typer.Option("--markers", help="Where markers come from: " + ", ".join(MARKER_SOURCES) + "."),
]
PairToleranceOption = Annotated[
    float | None,
    typer.Option(
        "--pair-tolerance-ms",
        metavar="MS",
        help="Left/right stamps this close are a stereo pair (default: 0.4 x the frame period).",
    ),
]

RadiusOption = Annotated[
    float, typer.Option("--radius", help="Candidate cloud radius around each mapped point, in px.")
]
RouteOption = Annotated[
    str,
    typer.Option(
        "--route", help="How the path is routed through the clouds: " + " or ".join(ROUTES) + "."
    ),
]


SELECTION: tuple[tuple[str, Any, Any], ...] = (
    ("left", LeftOption, None),
    ("right", RightOption, None),
    ("config", ConfigOption, None),
    ("calibration", CalibrationOption, None),
    ("markers", MarkersOption, "auto"),
    ("pair_tolerance_ms", PairToleranceOption, None),
)
"""The log-selection options: (parameter, its ``Annotated`` option, its default)."""


def log_selection(command: Callable[..., None]) -> Callable[..., None]:
    """Give a command that reads logs the log-selection options, declared and parsed here once.

    The command declares a keyword-only ``selection: IngestConfig`` instead of the options; its
    ``--help`` shows ``--left``, ``--right``, ``--config``, ``--calibration``, ``--markers`` and
    ``--pair-tolerance-ms`` after its own options, and it is called with them parsed (the config
    file read, the marker source checked) into ``selection``.
    """
    # typer reads each option from its parameter's ``Annotated`` (evaluated: this module's
    # annotations are strings); ``selection`` is the command's, not typer's
    hints = typing.get_type_hints(command, include_extras=True, localns={"IngestConfig": Any})
    own = [
        p.replace(annotation=hints[p.name])
        for p in inspect.signature(command).parameters.values()
        if p.name != "selection"
    ]
    added = [
        inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default, annotation=option)
        for name, option, default in SELECTION
    ]

    @functools.wraps(command)
    def parsed(*args: Any, **kwargs: Any) -> None:
        from tpi_logs.ingest.config import config_from_options

        chosen = {name: kwargs.pop(name) for name, _, _ in SELECTION}
        kwargs["selection"] = config_from_options(
            chosen["config"],
            chosen["left"],
            chosen["right"],
            check("marker_source", chosen["markers"], MARKER_SOURCES),
            chosen["pair_tolerance_ms"],
            chosen["calibration"] or (),
        )
        command(*args, **kwargs)

    parsed.__signature__ = inspect.Signature(own + added)  # type: ignore[attr-defined]
    parsed.__annotations__ = {p.name: p.annotation for p in own + added}
    return parsed


def _open_store(store: Path | None) -> "TemplateStore":
    from tpi_logs.store import TemplateStore

    return TemplateStore(store or default_store_path(), create=False)


@templates_app.command("list")
def templates_list(
    store: StoreOption = None,
    experiment: Annotated[
        int | None, typer.Option("--experiment", help="Only this experiment.")
    ] = None,
    as_json: JsonOption = False,
) -> None:
    """List the stored templates as a table."""
    from tpi_logs.store_console import print_templates

    with _open_store(store) as opened:
        summaries = opened.summaries(experiment)
    print_templates(summaries, opened.path, typer.echo, as_json=as_json)


@templates_app.command("show")
def templates_show(
    template_id: Annotated[str, typer.Argument(metavar="ID", help="Id or hash prefix.")],
    store: StoreOption = None,
    as_json: JsonOption = False,
) -> None:
    """Show one template: provenance, labels, calibration, path and feature counts by role."""
    from tpi_logs.store import template_details
    from tpi_logs.store_console import print_details

    with _open_store(store) as opened:
        details = template_details(opened.get(template_id))
    print_details(details, typer.echo, as_json=as_json)


@templates_app.command("rm")
def templates_rm(
    template_ids: Annotated[
        list[str] | None,
        typer.Argument(
            metavar="ID...", help="Exact ids, or at least 6 characters of each.", show_default=False
        ),
    ] = None,
    store: StoreOption = None,
    every: Annotated[bool, typer.Option("--all", help="Remove every template.")] = False,
    yes: Annotated[
        bool, typer.Option("--yes", "-y", help="Remove several without asking.")
    ] = False,
) -> None:
    """Remove templates from the store (all or none) and print what was removed.

    Removing more than one asks first, unless --yes; without a terminal to ask, --yes is needed.
    """
    from tpi_logs.store_console import removed_line

    ids = list(template_ids or [])
    if every == bool(ids):
        raise TpiError("templates rm: give template ids, or --all (not both)")
    with _open_store(store) as opened:
        if every:
            ids = [s.id for s in opened.summaries()]
            if not ids:
                typer.echo(f"{opened.path}: no templates to remove")
                return
        if len(ids) > 1 and not yes:
            what = f"all {len(ids)} templates" if every else f"{len(ids)} templates"
            if not sys.stdin.isatty():
                raise TpiError(f"templates rm: removing {what} needs --yes (no terminal to ask on)")
            if not typer.confirm(f"remove {what} from {opened.path}?", default=False):
                raise TpiError("templates rm: nothing removed")
        removed = opened.remove_many(ids)
    for summary in removed:
        typer.echo(removed_line(summary))


@app.command("view")
@log_selection
def view(
    logs: Annotated[
        list[Path] | None,
        typer.Argument(metavar="LOG...", help="Logs to replay: input, task or planned output."),
    ] = None,
    template: Annotated[
        str | None, typer.Option("--template", metavar="ID", help="Show a stored template.")
    ] = None,
    store: Annotated[
        Path | None, typer.Option("--store", help="Template store file (for --template).")
    ] = None,
    save: Annotated[
        Path | None, typer.Option("--save", metavar="FILE.rrd", help="Write a recording file.")
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Overwrite an existing --save file.")
    ] = False,
    serve: Annotated[bool, typer.Option("--serve", help="Host rerun's web viewer.")] = False,
    bind: Annotated[str, typer.Option("--bind", help="Address --serve listens on.")] = "127.0.0.1",
    port: Annotated[int, typer.Option("--port", help="Viewer gRPC port.")] = 9876,
    web_port: Annotated[int, typer.Option("--web-port", help="Web viewer HTTP port.")] = 9090,
    *,
    selection: "IngestConfig",
) -> None:
    """Review logs and templates on rerun's timeline (native viewer, --save or --serve)."""
    from tpi_logs.viewer.command import view as view_logs

    code = view_logs(
        logs or [],
        template_id=template,
        store=store,
        save=save,
        overwrite=force,
        serve_web=serve,
        bind=bind,
        port=port,
        web_port=web_port,
        echo=typer.echo,
        selection=selection,
    )
    raise typer.Exit(code)


@app.command("sample")
def sample(
    out_dir: Annotated[Path, typer.Argument(help="Folder to write the sample logs into.")],
    experiments: Annotated[
        str, typer.Option("--experiments", help="Experiments, e.g. 1-5, 3 or 1,4-5.")
    ] = "1-5",
    subjects: Annotated[int, typer.Option("--subjects", help="Subjects per experiment.")] = 15,
    fmt: Annotated[str, typer.Option("--format", help="mcap, ros2, ros2-mcap or ros1.")] = "mcap",
    seed: Annotated[int, typer.Option("--seed", help="Seed of the synthetic world.")] = 0,
    tasks: Annotated[
        bool, typer.Option("--tasks", help="Also write each demonstration's task log.")
    ] = False,
    raw: Annotated[bool, typer.Option("--raw", help="Raw rgb8 images instead of JPEG.")] = False,
    also: Annotated[
        list[str] | None,
        typer.Option("--also", help="Also write the first demonstration in this format."),
    ] = None,
    rate: Annotated[
        float, typer.Option("--rate", metavar="HZ", help="Frames per second of both cameras.")
    ] = 20.0,
    lens: Annotated[
        str, typer.Option("--lens", help="Lens model: plumb_bob or equidistant (fisheye).")
    ] = "plumb_bob",
) -> None:
    """Generate synthetic stereo demonstrations of the paper's five experiments as logs."""
    from tpi_logs.sample.console import write_with_progress
    from tpi_logs.sample.record import parse_experiments, sample_jobs

    jobs = sample_jobs(
        parse_experiments(experiments), subjects, fmt, seed, tasks, not raw, also or [], rate, lens
    )
    typer.echo(write_with_progress(out_dir, jobs))


@app.command("ingest")
@log_selection
def ingest(
    paths: Annotated[
        list[Path], typer.Argument(metavar="PATH...", help="Logs or folders, searched recursively.")
    ],
    store: StoreOption = None,
    verbose: Annotated[
        bool, typer.Option("--verbose", "-v", help="Every warning and skipped log in full.")
    ] = False,
    as_json: JsonOption = False,
    jobs: Annotated[
        int | None,
        typer.Option("--jobs", "-j", min=1, help="Logs read at once (default: one per core)."),
    ] = None,
    *,
    selection: "IngestConfig",
) -> None:
    """Turn logs of stereo demonstrations into templates in the store (idempotent)."""
    from rich.console import Console

    from tpi_logs.ingest.console import ingest_with_progress, outcomes_json, print_outcomes
    from tpi_logs.ingest.run import FAILED

    console = Console(stderr=as_json)  # the progress bars stay off stdout
    outcomes = ingest_with_progress(
        paths, store or default_store_path(), selection, console, jobs=jobs
    )
    if as_json:
        typer.echo(json.dumps(outcomes_json(outcomes), indent=1))
    else:
        print_outcomes(outcomes, console, verbose=verbose)
    raise typer.Exit(1 if any(o.status == FAILED for o in outcomes) else 0)


@app.command("info")
@log_selection
def info(
    log: Annotated[Path, typer.Argument(metavar="LOG", help="An MCAP, ROS 1 bag or ROS 2 bag.")],
    as_json: JsonOption = False,
    *,
    selection: "IngestConfig",
) -> None:
    """Show a log's topics with counts, which of them ingest would use and how, and the plan a
    planned log holds."""
    from rich.console import Console

    from tpi_logs.ingest.console import info_json, print_info
    from tpi_logs.ingest.info import describe
    from tpi_logs.ingest.planned import planned_summary

    details = describe(log, selection)
    try:
        plans = planned_summary(log)
    except LogError as exc:  # an older or foreign plan output: say so, show the rest
        plans = []
        typer.echo(f"warning: {exc} (the plan in it is not summarised)", err=True)
    if as_json:
        typer.echo(json.dumps(info_json(details, plans), indent=1))
    else:
        print_info(details, Console(), plans)
    raise typer.Exit(1 if details.problem else 0)


@app.command("plan")
@log_selection
def plan(
    task: Annotated[Path, typer.Option("--task", metavar="LOG", help="The task log to plan.")],
    store: StoreOption = None,
    template: Annotated[
        str | None, typer.Option("--template", metavar="ID", help="Plan from this template.")
    ] = None,
    experiment: Annotated[
        int | None, typer.Option("--experiment", help="Prefer templates of this experiment.")
    ] = None,
    top: Annotated[int, typer.Option("--top", help="Also write the N best as alternatives.")] = 1,
    fuse: Annotated[
        int, typer.Option("--fuse", help="Fuse the K best templates into one plan (1: no fusion).")
    ] = 1,
    space: Annotated[str, typer.Option("--space", help=" or ".join(SPACES) + ".")] = "image",
    out: Annotated[
        Path | None, typer.Option("--out", help="Output log (default: beside the task, .planned).")
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Overwrite an existing output (and --save-rrd file).")
    ] = False,
    lam: Annotated[float, typer.Option("--lam", help="Warp regularisation lambda.")] = 0.0,
    radius: RadiusOption = 2.0,
    route: RouteOption = "dp",
    show: Annotated[bool, typer.Option("--rerun", help="Show the planning in rerun.")] = False,
    save_rrd: Annotated[
        Path | None, typer.Option("--save-rrd", metavar="FILE", help="Save it as a .rrd file.")
    ] = None,
    as_json: JsonOption = False,
    *,
    selection: "IngestConfig",
) -> None:
    """Plan a task log from the stored templates and write the plan into a new log."""
    from tpi_logs.planning import PlanOptions, run_plan, summary_lines

    options = PlanOptions(
        experiment=experiment,
        top=top,
        fuse=fuse,
        space=check("space", space, SPACES),
        lam=lam,
        radius=radius,
        route=check("route", route, ROUTES),
    )
    options.check()
    if save_rrd is not None and save_rrd.suffix != ".rrd":
        raise TpiError(f"{save_rrd}: a rerun recording must end in .rrd")
    if save_rrd is not None:
        check_output(save_rrd, overwrite=force)  # before planning, not after
    store_path = store or default_store_path()
    done = run_plan(
        task,
        store_path,
        options,
        template_id=template,
        out_path=out,
        force=force,
        config=selection,
    )
    if as_json:
        from tpi_logs.planning.console import plan_facts

        typer.echo(json.dumps(plan_facts(done), indent=1, allow_nan=False))
    else:
        for line in summary_lines(done):
            typer.echo(line)
    if save_rrd is not None or show:
        from tpi_logs.viewer import open_viewer
        from tpi_logs.viewer import save_rrd as write_rrd
        from tpi_logs.viewer.output import has_display, viewer_hint
        from tpi_logs.viewer.review import plan_builder

        if save_rrd is not None:
            typer.echo(f"wrote {write_rrd(save_rrd, plan_builder(done), overwrite=force)}")
        if show and not has_display():  # the plan is written: say how to look at it, exit 0
            typer.echo(viewer_hint(done.out_path, save_rrd), err=True)
        elif show:
            open_viewer(plan_builder(done))


@app.command("evaluate")
def evaluate(
    out: Annotated[Path, typer.Option("--out", metavar="DIR", help="Folder for the report.")],
    store: StoreOption = None,
    tasks: Annotated[
        list[Path] | None,
        typer.Option("--tasks", metavar="PATH", help="Task logs (default: the stored scenes)."),
    ] = None,
    fuse: Annotated[
        int,
        typer.Option("--fuse", help="Also plans fused from the K best templates (1: no fusion)."),
    ] = 1,
    baseline: Annotated[
        bool, typer.Option("--baseline/--no-baseline", help="DMP baseline (bench extra).")
    ] = True,
    workers: Annotated[
        int | None, typer.Option("--workers", help="Local processes (default: all cores).")
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option("--scheduler", metavar="ADDRESS", help="Dask scheduler, or 'local'."),
    ] = None,
    radius: RadiusOption = 2.0,
    force: Annotated[
        bool, typer.Option("--force", help="Replace an earlier evaluation in --out.")
    ] = False,
    route: RouteOption = "dp",
) -> None:
    """The paper's N×N cross-validation of the stored templates (Tables I–IV, plots)."""
    from tpi_logs.evaluation.cases import StudyOptions
    from tpi_logs.evaluation.console import evaluate_with_progress

    options = StudyOptions(
        radius=radius, route=check("route", route, ROUTES), fuse=fuse, baseline=baseline
    )
    options.check()
    lines = evaluate_with_progress(
        store or default_store_path(),
        out,
        options,
        task_paths=tasks or [],
        workers=workers,
        scheduler=scheduler,
        force=force,
    )
    for line in lines:
        typer.echo(line)


@app.command("demo")
def demo(
    out: Annotated[Path, typer.Option("--out", metavar="DIR", help="Folder for every result.")],
    logs: Annotated[
        Path | None,
        typer.Option("--logs", help="Demonstration and task logs (default: the bundled samples)."),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Write into a non-empty folder (replacing a demo's).")
    ] = False,
) -> None:
    """The whole pipeline in one go: ingest, plan a task, cross-validate, a rerun recording."""
    from rich.console import Console
    from rich.progress import Progress

    from tpi_logs.pipeline import BUNDLED_LOGS, run_demo

    console = Console(stderr=True)
    if not console.is_terminal:  # no bar to draw: stderr stays clean for the one-line errors
        run_demo(out, logs or BUNDLED_LOGS, echo=typer.echo)
        return
    with Progress(console=console, transient=True) as bar:
        task = bar.add_task("", total=None)

        def progress(step: str, done: int, total: int) -> None:
            bar.update(task, description=step, completed=done, total=total or None)

        run_demo(out, logs or BUNDLED_LOGS, force=force, echo=typer.echo, progress=progress)


_TYPE_WORDS = {"int": "N", "float": "NUMBER", "str": "TEXT", "path": "PATH", "Path": "PATH"}


def _type_labels(command: Any) -> Any:
    """Help without Python types (``<bool>``, ``<list[Path]>``): flags and arguments show none,
    option values a word (N, NUMBER, TEXT, PATH); explicit metavars (ID, FILE.rrd) stay."""
    for sub in getattr(command, "commands", {}).values():
        _type_labels(sub)
    for param in command.params:
        shown = param.display_type_rich

        argument = param.param_type_name == "argument"

        def label(ctx: Any, shown: Any = shown, argument: bool = argument) -> str | None:
            text = shown(ctx)
            if argument or text is None or not text.startswith("<"):
                return None if argument else text
            inner = text.strip("<>.")
            many = inner.startswith("list[")
            word = _TYPE_WORDS.get(inner.removeprefix("list[").rstrip("]"))
            if inner == "bool" or word is None:
                return None
            return f"{word}..." if many else word

        param.display_type_rich = label
    help_option = command.get_help_option

    def plain_help(ctx: Any) -> Any:
        option = help_option(ctx)
        if option is not None:
            option.display_type_rich = lambda ctx: None
        return option

    command.get_help_option = plain_help
    return command


FLAGS: dict[str, str] = {
    "space": "--space",
    "route": "--route",
    "top": "--top",
    "fuse": "--fuse",
    "lam": "--lam",
    "radius": "--radius",
    "scheduler": "--scheduler",
    "workers": "--workers",
    "port": "--port",
    "web_port": "--web-port",
    "marker_source": "--markers",
    "experiments": "--experiments",
    "subjects": "--subjects",
    "fmt": "--format",
}
"""Library argument → the option that sets it, for messages."""


def message(exc: TpiError) -> str:
    """The error's message in the command line's words: an argument becomes its flag."""
    text = str(exc)
    argument = getattr(exc, "argument", None) if isinstance(exc, InvalidArgumentError) else None
    if argument in FLAGS and text.startswith(argument):
        return FLAGS[argument] + text[len(argument) :]
    return text


def error_line(exc: BaseException) -> str:
    """One line for an error that reached the command line: the path and the cause."""
    if isinstance(exc, TpiError):
        return message(exc)
    if isinstance(exc, OSError):
        where = " -> ".join(str(f) for f in (exc.filename, exc.filename2) if f is not None)
        cause = exc.strerror or str(exc) or type(exc).__name__
        return f"{where}: {cause}" if where else cause
    if isinstance(exc, sqlite3.Error):
        return f"template store: {exc} (SQLite {type(exc).__name__})"
    if isinstance(exc, MemoryError):
        return "out of memory (try smaller inputs or options)"
    return (
        f"internal error: {type(exc).__name__}: {exc} "
        f"(set {TRACEBACK_VAR}=1 to see the traceback, and please report it)"
    )


TRACEBACK_VAR = "TPI_LOGS_TRACEBACK"


def run() -> None:
    """The command line (``program`` runs it as a program): any error becomes one line on stderr
    and a non-zero exit code.

    Usage errors (an unknown option, a value of the wrong type) exit 2, everything else 1.
    ``$TPI_LOGS_TRACEBACK=1`` lets errors that are not the user's (a bug) raise with their
    traceback instead.
    """
    try:
        command = _type_labels(light_values(typer.main.get_command(app)))
        code = command.main(prog_name="tpi-logs", standalone_mode=False)
    except typer.Abort:
        typer.echo("error: aborted", err=True)
        sys.exit(130)
    except Exception as exc:
        if _is_usage_error(exc):
            _usage_error(exc)
        if not isinstance(exc, TpiError | OSError | sqlite3.Error | MemoryError) and os.environ.get(
            TRACEBACK_VAR
        ):
            raise
        typer.echo(f"error: {error_line(exc)}", err=True)
        sys.exit(1)
    sys.exit(code or 0)


def program() -> None:
    """``run()`` as a program (``python -m tpi_logs``, the ``tpi-logs`` script): once the command
    is done, the exit handlers run and the output streams are flushed as at any exit, then the
    process ends without tearing the interpreter down (freeing every module and object: ~0.1 s
    of CPU after a plan, as much as its matching and planning together). Every file a command
    writes is closed and renamed into place before ``run`` returns. A process that loaded
    rerun ends the ordinary way (its recording sinks flush in the interpreter's own teardown),
    as does one with a thread that is not a daemon still running (the teardown joins it), one
    run under a profiler or debugger (``python -m cProfile -m tpi_logs``: it writes its output
    after the teardown), and so does an error that escapes ``run`` with its traceback."""
    try:
        run()
        code: object = 0
    except SystemExit as exc:
        code = exc.code
    others = [t for t in threading.enumerate() if t is not threading.main_thread()]
    watched = sys.getprofile() is not None or sys.gettrace() is not None  # cProfile, a debugger
    if "rerun" in sys.modules or watched or any(not t.daemon for t in others):
        sys.exit(code)  # the teardown joins those threads; a profiler writes its output after it
    if code is not None and not isinstance(code, int):
        print(code, file=sys.stderr)  # what sys.exit does with a message
        code = 1
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # a closed pipe (``| head``): Python's own exit status then
        code = code or 120
    os._exit(code or 0)


def _is_usage_error(exc: BaseException) -> bool:
    """Click's (typer's) usage errors: they carry a message to format and an exit code."""
    return hasattr(exc, "format_message") and hasattr(exc, "exit_code")


def _usage_error(exc: Any) -> None:
    """One line naming the command and the problem, exit 2; no arguments at all: the help."""
    message = " ".join(exc.format_message().split())
    ctx = getattr(exc, "ctx", None)
    if not message and ctx is not None:
        typer.echo(ctx.get_help())
        sys.exit(0)
    where = f"{ctx.command_path}: " if ctx is not None else ""
    hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
    typer.echo(f"error: {where}{message}{hint}", err=True)
    sys.exit(exc.exit_code)
