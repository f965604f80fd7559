"""``tpi-logs view``: logs and stored templates into one recording, then to a file or a viewer."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb
from rich.console import Console

from tpi_logs.atomic import check_outside
from tpi_logs.errors import InvalidArgumentError, TpiError
from tpi_logs.ingest.config import IngestConfig
from tpi_logs.ingest.tf_baseline import TfBaseline, tf_calibration
from tpi_logs.progress import transient_bar
from tpi_logs.store import TemplateStore, default_store_path
from tpi_logs.template import Template
from tpi_logs.viewer.layout import blueprint, log_legend
from tpi_logs.viewer.model import log_template
from tpi_logs.viewer.output import (
    DEFAULT_BIND,
    DEFAULT_GRPC_PORT,
    DEFAULT_WEB_PORT,
    open_viewer,
    save_rrd,
    serve,
)
from tpi_logs.viewer.scene import Progress as OnProgress
from tpi_logs.viewer.scene import SceneSummary, log_scene_log


@contextmanager
def progress_bar(label: str) -> Iterator[OnProgress]:
    """A transient progress bar on stderr (silent when stderr is not a terminal)."""
    console = Console(stderr=True)  # off a terminal, a bar's closing newline precedes errors
    with transient_bar(console) as bar:
        task = bar.add_task(label, total=None)
        yield lambda done, total: bar.update(task, completed=done, total=total)


def selected_cameras(
    log: Path, selection: IngestConfig | None
) -> tuple[dict[str, str], set[str], tuple[str, ...] | None, TfBaseline | None]:
    """``(topic -> camera, topics to leave out, side-by-side topics, baseline from /tf_static)``
    of the stereo pair the selection picks (the third None where discovery made no pair:
    ``log_scene_log`` decides; the last None unless the right CameraInfo lacks the baseline
    that the log's ``/tf_static`` gives, as ingest reads it: ``ingest.tf_baseline``).

    The other image and CameraInfo topics of a record-all log are left out. A log whose
    topics fit several stereo pairs equally is refused as ingest, plan and info refuse it
    (``AmbiguousTopicsError``: the candidates and the ``--left``/``--right`` to pass). A log
    discovery cannot make a pair of for another reason (a planned output, no calibration, grey
    cameras) is shown as its names say, unless the user selected topics, which must then be
    right.
    """
    from tpi_logs.ingest.build import select_streams
    from tpi_logs.ingest.discover import CAMERA_INFO, COMPRESSED, IMAGE, AmbiguousTopicsError
    from tpi_logs.logs.read import LogReader

    asked = selection is not None and selection != IngestConfig()
    with LogReader(Path(log)) as reader:
        try:
            streams, _ = select_streams(reader, selection)
        except AmbiguousTopicsError:
            raise
        except TpiError:
            if asked:
                raise
            return {}, set(), None, None
        try:
            from_tf = tf_calibration(reader, streams)
        except TpiError:  # shown as the log has it, as a zero baseline is
            from_tf = None
        kinds = (IMAGE, COMPRESSED, CAMERA_INFO)
        cameras = {t: i.msgtype for t, i in reader.topics.items() if i.msgtype in kinds}
    names = {}
    for side, cam in streams.cameras.items():
        for topic in (cam.image, cam.info):
            if topic:
                names[topic] = side
    split = (streams.side_by_side,) if streams.side_by_side else ()
    for topic in split:
        del names[topic]  # both cameras': not one camera's name
    left_out = {t for t in cameras if t not in names and t not in split}
    return names, left_out, split, from_tf


def scene_builder(
    logs: Sequence[Path],
    template: Template | None,
    echo: Callable[[str], None],
    selection: IngestConfig | None = None,
) -> Callable[[rr.RecordingStream], rrb.Blueprint]:
    """A builder that replays ``logs`` (overlaid on their stamps) and shows ``template``."""
    chosen = {log: selected_cameras(log, selection) for log in logs}

    def build(rec: rr.RecordingStream) -> rrb.Blueprint:
        log_legend(rec)
        summaries: list[SceneSummary] = []
        for log in logs:
            names, skip, split, from_tf = chosen[log]
            projections = {}
            if from_tf is not None:
                echo(f"note: {log}: {from_tf.note}")
                projections[from_tf.right_info] = from_tf.stereo.right.P
            with progress_bar(f"replaying {log}") as progress:
                tolerance = selection.stream.tolerance_ns if selection is not None else None
                summaries.append(
                    log_scene_log(
                        rec,
                        log,
                        progress=progress,
                        names=names,
                        skip=skip,
                        tolerance_ns=tolerance,
                        split=split,
                        projections=projections,
                    )
                )
            echo(summaries[-1].describe())
        cameras = sorted({c for s in summaries for c, n in s.frames.items() if n})
        spaces = sorted({space for s in summaries for space in s.spaces})
        facts = [f for s in summaries for f in s.facts]
        sizes = {c: size for s in summaries for c, size in s.sizes.items()}
        if template is not None:
            log_template(rec, template, rig=not logs)
            spaces += [f"template/{c}" for c in template.paths]
            echo(
                f"template {template.id}: {len(template.stamps)} steps, "
                f"{len(template.marker_names)} markers"
            )
        return blueprint(
            cameras=cameras,
            plan_spaces=spaces,
            facts=facts,
            series=template is not None,  # the template's per-step reprojection error
            image_sizes=sizes,
        )

    return build


def view(
    logs: Sequence[Path],
    *,
    template_id: str | None = None,
    store: Path | None = None,
    save: Path | None = None,
    overwrite: bool = False,
    serve_web: bool = False,
    bind: str = DEFAULT_BIND,
    port: int = DEFAULT_GRPC_PORT,
    web_port: int = DEFAULT_WEB_PORT,
    echo: Callable[[str], None] = print,
    selection: IngestConfig | None = None,
) -> int:
    """Show ``logs`` and the stored template ``template_id``; returns an exit code.

    ``save`` writes an .rrd (headless; an existing file is replaced only with ``overwrite``);
    ``serve_web`` hosts rerun's web viewer on ``bind``
    (127.0.0.1 unless asked otherwise); otherwise the native viewer opens if there is a display.
    ``selection`` (``--left/--right/--calibration/--config``) picks the stereo pair shown.
    """
    if not logs and template_id is None:
        raise InvalidArgumentError("nothing to view: give logs and/or a template id")
    for name, value in (("port", port), ("web_port", web_port)):
        if not 1 <= value <= 65535:
            raise InvalidArgumentError(
                f"{name} {value}: must be a TCP port, 1-65535", argument=name
            )
    if save is not None:
        check_outside(save, logs, what="the log", flag="--save")
    template = None
    if template_id is not None:
        with TemplateStore(store or default_store_path(), create=False) as opened:
            template = opened.get(template_id)
    build = scene_builder(logs, template, echo, selection)
    if serve_web:
        if save is not None:  # written first; the server is sent a quiet second replay
            save_rrd(save, build, overwrite=overwrite)
            build = scene_builder(logs, template, lambda line: None, selection)
        return serve(build, bind=bind, port=port, web_port=web_port)
    if save is not None:
        echo(f"wrote {save_rrd(save, build, overwrite=overwrite)}")
        return 0
    open_viewer(build, port=port)
    return 0
