"""The commands on logs: ``view``, ``sample``, ``ingest`` and ``info``."""

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from tpi_logs.cli.app import app
from tpi_logs.cli.options import JsonOption, StoreOption, default_store_path, log_selection
from tpi_logs.errors import LogError

if TYPE_CHECKING:
    from tpi_logs.ingest.config import IngestConfig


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
    """Show a log's topics with counts, which ingest would use and how, and the plan it holds."""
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
