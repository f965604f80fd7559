"""The commands that plan: ``plan`` (a task log), ``evaluate`` (the study) and ``demo``."""

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from tpi_logs.atomic import check_output, check_outside
from tpi_logs.choices import ROUTES, SPACES, check
from tpi_logs.cli.app import app
from tpi_logs.cli.options import (
    JsonOption,
    RadiusOption,
    RouteOption,
    StoreOption,
    default_store_path,
    log_selection,
)
from tpi_logs.errors import TpiError

if TYPE_CHECKING:
    from tpi_logs.ingest.config import IngestConfig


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
    top: Annotated[
        int,
        typer.Option(
            "--top",
            help="Plans from the N best templates (1: the plan only; the others as "
            "/tpi/plan/alternatives/<rank>).",
        ),
    ] = 1,
    fuse: Annotated[
        int, typer.Option("--fuse", help="Fuse the K best templates into one plan (1: no fusion).")
    ] = 1,
    space: Annotated[
        str,
        typer.Option(
            "--space",
            help="image: plan in each camera's pixels, then triangulate; world: one 3-D warp in "
            "metres.",
        ),
    ] = "image",
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", help="Output log, in the task's format (default: beside the task, .planned)."
        ),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Overwrite an existing output (and --save-rrd file).")
    ] = False,
    lam: Annotated[
        float,
        typer.Option(
            "--lam",
            help="Thin-plate-spline regularisation lambda (0: the warp passes through every "
            "match; larger: smoother, passing near them).",
        ),
    ] = 0.0,
    radius: RadiusOption = None,
    route: RouteOption = "dp",
    show: Annotated[bool, typer.Option("--rerun", help="Show the planning in rerun.")] = False,
    save_rrd: Annotated[
        Path | None,
        typer.Option(
            "--save-rrd", metavar="FILE", help="Save the planning's rerun recording (FILE.rrd)."
        ),
    ] = None,
    as_json: JsonOption = False,
    *,
    selection: "IngestConfig",
) -> None:
    """Plan a task log from the stored templates and write the plan into a new log."""
    from tpi_logs.planning import PlanOptions, run_plan, summary_lines

    space = check("space", space, SPACES)
    if radius is not None and space == "world":
        world = PlanOptions().world_radius * 1000
        raise TpiError(
            f"--radius is the image-space cloud radius in px; --space world plans with a "
            f"{world:g} mm cloud (leave --radius out)"
        )
    options = PlanOptions(
        experiment=experiment,
        top=top,
        fuse=fuse,
        space=space,
        lam=lam,
        route=check("route", route, ROUTES),
        **({} if radius is None else {"radius": radius}),
    )
    options.check()
    if save_rrd is not None and save_rrd.suffix != ".rrd":
        raise TpiError(f"{save_rrd}: a rerun recording must end in .rrd")
    if save_rrd is not None:
        check_outside(save_rrd, [task], what="the task log", flag="--save-rrd")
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
    plots: Annotated[
        bool,
        typer.Option("--plots/--no-plots", help="Draw the figures (heatmaps and Fig. 3)."),
    ] = True,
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
        plots=plots,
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
