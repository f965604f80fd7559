"""Messages of the log contract from the synthetic world, written as MCAP, ROS 2 or ROS 1 logs.

One log per demonstration (or task scene): ``/tpi/demo_info`` once, then per stereo frame both
images, both ``CameraInfo`` and the ground truth (3-D markers, their raw projections with
visibility), plus ``/tpi/ground_truth/waypoint`` once in experiment 5.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from tpi_logs import __version__
from tpi_logs.errors import OutputError, TpiError
from tpi_logs.lifetime import pool_worker
from tpi_logs.logs.formats import LogFormat
from tpi_logs.logs.messages import header, points
from tpi_logs.logs.schemas import typestore
from tpi_logs.logs.write import LogWriter
from tpi_logs.sample.render import Renderer
from tpi_logs.sample.world import LENSES, RATE_HZ, SUBJECTS, Demonstration, make_demonstration
from tpi_logs.template import CAMERAS, MARKERS, Calibration

JPEG_QUALITY = 85
JPEG_PARAMS = [
    cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY,
    cv2.IMWRITE_JPEG_SAMPLING_FACTOR, cv2.IMWRITE_JPEG_SAMPLING_FACTOR_444,
]  # fmt: skip
"""Full-resolution chroma keeps small marker discs' centroids within 0.5 px."""
GENERATOR = f"tpi-logs {__version__} sample"
EXTENSIONS: dict[LogFormat, str] = {
    LogFormat.MCAP: ".mcap",
    LogFormat.ROS1: ".bag",
    LogFormat.ROS2: "_ros2",
    LogFormat.ROS2_MCAP: "_ros2-mcap",
}
"""File name ending per format (ROS 2 bags are directories)."""
WAYPOINT_TOLERANCE = 0.03  # m, half the patch's side
GROUND_TRUTH_DECIMALS = {"m": 6, "px": 4}
"""Ground truth is written rounded to 1 µm (3-D, metres) and 1e-4 px (pixels): the sample world's
trigonometry differs in the last bits between C math libraries (~1e-16), rounding makes the bytes
the same on every machine (``sample_logs/SHA256SUMS``), far below any tolerance of the tests."""


def _rounded(values: np.ndarray, unit: str) -> np.ndarray:
    out = np.round(np.asarray(values, dtype=np.float64), GROUND_TRUTH_DECIMALS[unit])
    return out + 0.0  # -0.0 → 0.0, so the sign bit does not depend on the machine either


def camera_info(cal: Calibration, stamp_ns: int) -> object:
    """The ``sensor_msgs/msg/CameraInfo`` of one camera."""
    t = typestore().types
    roi = t["sensor_msgs/msg/RegionOfInterest"](
        x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
    )
    return t["sensor_msgs/msg/CameraInfo"](
        header=header(stamp_ns, cal.frame_id), height=cal.height, width=cal.width,
        distortion_model=cal.distortion_model, d=np.asarray(cal.D, np.float64),
        k=cal.K.astype(np.float64).ravel(), r=cal.R.astype(np.float64).ravel(),
        p=cal.P.astype(np.float64).ravel(), binning_x=0, binning_y=0, roi=roi,
    )  # fmt: skip


def encode_jpeg(rgb: np.ndarray) -> np.ndarray:
    """The JPEG bytes (uint8 array) of an RGB frame, as the sample logs carry it."""
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), JPEG_PARAMS)
    if not ok:
        raise TpiError("JPEG encoding of a sample frame failed")
    return buf.ravel()


def image_message(rgb: np.ndarray, stamp_ns: int, frame_id: str, compressed: bool) -> object:
    """``CompressedImage`` (jpeg) or raw ``Image`` (rgb8) of an RGB frame."""
    t = typestore().types
    head = header(stamp_ns, frame_id)
    if compressed:
        data = encode_jpeg(rgb)
        return t["sensor_msgs/msg/CompressedImage"](header=head, format="jpeg", data=data)
    h, w = rgb.shape[:2]
    return t["sensor_msgs/msg/Image"](
        header=head, height=h, width=w, encoding="rgb8", is_bigendian=0, step=3 * w,
        data=np.ascontiguousarray(rgb).ravel(),
    )  # fmt: skip


def markers_message(xyz: np.ndarray, visible: np.ndarray, stamp_ns: int, frame_id: str) -> object:
    """``tpi_msgs/msg/TrackedMarkers``: 3-D metres, or raw pixels with z = 0 (rounded as
    ``GROUND_TRUTH_DECIMALS``)."""
    if xyz.shape[1] == 2:
        xyz = np.concatenate([_rounded(xyz, "px"), np.zeros((len(xyz), 1))], axis=1)
    else:
        xyz = _rounded(xyz, "m")
    return typestore().types["tpi_msgs/msg/TrackedMarkers"](
        header=header(stamp_ns, frame_id), names=list(MARKERS), positions=points(xyz),
        visible=np.asarray(visible, bool), rectified=False,
    )  # fmt: skip


def _demo_info(demo: Demonstration, stamp_ns: int) -> object:
    return typestore().types["tpi_msgs/msg/DemoInfo"](
        header=header(stamp_ns, ""), kind=demo.kind, experiment=demo.experiment,
        subject=demo.subject, trial=1, seed=demo.seed, scene=f"sample experiment {demo.experiment}",
        generator=GENERATOR,
    )  # fmt: skip


def _waypoints(demo: Demonstration, stamp_ns: int) -> object:
    return typestore().types["tpi_msgs/msg/Waypoints"](
        header=header(stamp_ns, demo.calibration.left.frame_id),
        points=points(_rounded(demo.waypoint, "m")),
        tolerances=np.full(len(demo.waypoint), WAYPOINT_TOLERANCE), obstacle_centres=[],
        obstacle_radii=np.zeros(0),
    )  # fmt: skip


def image_topic(camera: str, compressed: bool) -> str:
    """The contract's image topic of ``camera``."""
    return f"/stereo/{camera}/image_raw" + ("/compressed" if compressed else "")


def write_log(path: Path, demo: Demonstration, fmt: LogFormat | str, *, task: bool = False,
              compressed: bool = True) -> Path:  # fmt: skip
    """Record ``demo`` (its task scene when ``task``) into a log at ``path``; atomic."""
    fmt = LogFormat(fmt)
    return write_logs({fmt: path}, demo, task=task, compressed=compressed)[fmt]


def write_logs(paths: Mapping[LogFormat | str, Path], demo: Demonstration, *, task: bool = False,
               compressed: bool = True) -> dict[LogFormat, Path]:  # fmt: skip
    """Record ``demo`` (its task scene when ``task``) into one log per format, at ``paths[fmt]``;
    each atomic. Every frame is rendered (and JPEG-encoded) and every message serialised once
    for all the formats: each log holds the bytes :func:`write_log` writes into it alone."""
    targets = {LogFormat(fmt): Path(path) for fmt, path in paths.items()}
    if task:
        demo = demo.task()
    renderer = Renderer(demo)
    image_type = "sensor_msgs/msg/" + ("CompressedImage" if compressed else "Image")
    markers_type = "tpi_msgs/msg/TrackedMarkers"
    cals = demo.calibration.cameras
    types = typestore()
    with contextlib.ExitStack() as stack:
        logs = [stack.enter_context(LogWriter(path, fmt)) for fmt, path in targets.items()]

        def write(topic: str, msgtype: str, message: object, stamp: int) -> None:
            data = types.serialize_cdr(message, msgtype)
            for log in logs:
                log.write_cdr(topic, msgtype, data, stamp)

        t0 = int(min(demo.stamps[0], demo.stamps_right[0]))
        write("/tpi/demo_info", "tpi_msgs/msg/DemoInfo", _demo_info(demo, t0), t0)
        if len(demo.waypoint):
            write("/tpi/ground_truth/waypoint", "tpi_msgs/msg/Waypoints", _waypoints(demo, t0), t0)
        for i in range(demo.frames):
            stamps = {"left": int(demo.stamps[i]), "right": int(demo.stamps_right[i])}
            out: list[tuple[int, str, str, object]] = []
            for cam in sorted(CAMERAS, key=stamps.__getitem__):
                image, gt, visible = renderer.render(i, cam)
                stamp, frame = stamps[cam], cals[cam].frame_id
                out += [
                    (stamp, f"/stereo/{cam}/camera_info", "sensor_msgs/msg/CameraInfo",
                     camera_info(cals[cam], stamp)),
                    (stamp, image_topic(cam, compressed), image_type,
                     image_message(image, stamp, frame, compressed)),
                    (stamp, f"/tpi/ground_truth/{cam}/markers", markers_type,
                     markers_message(gt, visible, stamp, frame)),
                ]  # fmt: skip
            stamp = stamps["left"]
            out.append((stamp, "/tpi/ground_truth/markers", markers_type,
                        markers_message(demo.markers[i], np.ones(len(MARKERS), bool), stamp,
                                        cals["left"].frame_id)))  # fmt: skip
            for stamp, topic, msgtype, message in sorted(out, key=lambda m: m[0]):
                write(topic, msgtype, message, stamp)
    return targets


def log_name(experiment: int, subject: int, fmt: LogFormat | str, *, task: bool = False) -> str:
    """File name of a sample log, e.g. ``exp1_subj01.mcap`` or ``task_exp5_subj03.bag``."""
    stem = f"{'task_' if task else ''}exp{experiment}_subj{subject:02d}"
    return stem + EXTENSIONS[LogFormat(fmt)]


@dataclass(frozen=True)
class Job:
    """One log to write."""

    experiment: int
    subject: int
    fmt: LogFormat
    task: bool
    seed: int
    compressed: bool
    rate_hz: float = RATE_HZ
    lens: str = "plumb_bob"


@dataclass(frozen=True)
class Written:
    """A written log: path, number of stereo frames, size on disk in bytes."""

    path: Path
    frames: int
    bytes: int


def parse_experiments(text: str) -> list[int]:
    """Experiments from ``"1-5"``, ``"2"`` or ``"1,3-4"``."""
    chosen: list[int] = []
    try:
        for part in text.split(","):
            first, _, last = part.strip().partition("-")
            chosen += range(int(first), int(last or first) + 1)
    except ValueError:
        raise TpiError(f"--experiments {text!r}: write e.g. 1-5, 3 or 1,4-5") from None
    if not chosen or any(e not in range(1, 6) for e in chosen):
        raise TpiError(f"--experiments {text!r}: experiments are 1 to 5")
    return sorted(set(chosen))


def summary(written: Sequence[Written], seconds: float) -> str:
    """One line about a written set: logs, frames, size, time."""
    frames = sum(w.frames for w in written)
    megabytes = sum(w.bytes for w in written) / 1e6
    return (
        f"wrote {len(written)} logs, {frames} stereo frames, {megabytes:.1f} MB in {seconds:.1f} s"
    )


def _size(path: Path) -> int:
    if path.is_dir():
        return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    return path.stat().st_size


def _demonstration(job: Job) -> tuple[object, ...]:
    """What a job records, whatever its format: jobs alike in it share one rendering."""
    return (job.experiment, job.subject, job.task, job.seed, job.compressed, job.rate_hz, job.lens)


def _run(args: tuple[Path, Sequence[Job]]) -> list[Written]:
    """Write the logs of ``jobs`` (one demonstration in several formats) in one rendering."""
    out_dir, jobs = args
    job = jobs[0]
    demo = make_demonstration(job.experiment, job.subject, job.seed, job.rate_hz, job.lens)
    paths = {j.fmt: out_dir / log_name(j.experiment, j.subject, j.fmt, task=j.task) for j in jobs}
    write_logs(paths, demo, task=job.task, compressed=job.compressed)
    frames = demo.task().frames if job.task else demo.frames
    return [Written(paths[j.fmt], frames, _size(paths[j.fmt])) for j in jobs]


def _format(name: LogFormat | str) -> LogFormat:
    try:
        return LogFormat(name)
    except ValueError:
        choices = ", ".join(f.value for f in LogFormat)
        raise TpiError(f"--format {name!r}: unknown log format (choose {choices})") from None


def sample_jobs(experiments: Iterable[int], subjects: int, fmt: LogFormat | str, seed: int,
                tasks: bool, compressed: bool = True,
                also: Sequence[LogFormat | str] = (),
                rate_hz: float = RATE_HZ, lens: str = "plumb_bob") -> list[Job]:  # fmt: skip
    """The logs of a sample set: demonstrations (and task logs) of every experiment x subject,
    plus the first demonstration again in each format of ``also``, at ``rate_hz`` frames/s,
    through ``lens`` (``world.LENSES``)."""
    experiments = list(experiments)
    fmt, also = _format(fmt), [_format(f) for f in also]
    if subjects < 1 or subjects > SUBJECTS:
        raise TpiError(f"--subjects {subjects}: must be between 1 and {SUBJECTS}")
    if not experiments or any(e not in range(1, 6) for e in experiments):
        raise TpiError(f"--experiments {experiments}: must be experiments between 1 and 5")
    if not 1.0 <= rate_hz <= 240.0:
        raise TpiError(f"--rate {rate_hz:g}: must be between 1 and 240 (frames per second)")
    if lens not in LENSES:
        raise TpiError(f"--lens {lens!r}: must be one of {', '.join(LENSES)}")
    for k, extra in enumerate(also):
        if extra is fmt or extra in also[:k]:
            raise TpiError(f"--also {extra.value}: that log is written in {extra.value} already")
    jobs = [Job(e, s, fmt, task, seed, compressed, rate_hz, lens)
            for task in (False, True)[: 1 + tasks]
            for e in experiments for s in range(1, subjects + 1)]  # fmt: skip
    jobs += [Job(experiments[0], 1, f, False, seed, compressed, rate_hz, lens) for f in also]
    return jobs


def write_sample_set(out_dir: Path, jobs: Sequence[Job],
                     progress: Callable[[Written], None] | None = None,
                     workers: int | None = None) -> list[Written]:  # fmt: skip
    """Write ``jobs`` into ``out_dir`` (in parallel processes); each log appears atomically.

    The jobs of one demonstration (its formats) are written together, each frame rendered once
    for all of them. ``progress`` is called as each log is written; the result is in the order of
    ``jobs``."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe = out_dir / ".tpi-write-probe"
        probe.touch()
        probe.unlink()
    except OSError as exc:
        raise TpiError(f"{out_dir}: cannot write there ({exc.strerror})") from None
    order: dict[Path, int] = {}  # each log's place in ``jobs``
    for job in jobs:  # all names checked before any log is written: none or all appear
        path = out_dir / log_name(job.experiment, job.subject, job.fmt, task=job.task)
        if os.path.lexists(path):
            raise OutputError(path, "exists; sample never replaces a file (choose another folder)")
        if path in order:
            raise OutputError(path, "is named by two jobs (a format given twice?)")
        order[path] = len(order)
    groups: dict[tuple[object, ...], list[Job]] = {}
    for job in jobs:  # each demonstration rendered once for all the formats it is written in
        groups.setdefault(_demonstration(job), []).append(job)
    workers = workers or min(len(groups), os.cpu_count() or 1)
    args = [(out_dir, group) for group in groups.values()]
    done: list[Written] = []
    with (
        ProcessPoolExecutor(workers, initializer=pool_worker)
        if workers > 1
        else contextlib.nullcontext() as pool
    ):
        for group in pool.map(_run, args) if pool else map(_run, args):
            for written in group:
                done.append(written)
                if progress:
                    progress(written)
    return sorted(done, key=lambda w: order[w.path])
