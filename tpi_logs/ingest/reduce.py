"""Pure post-processing of one pass: marker pixels → undistorted, gap-free, smoothed, 3-D paths.

A pure function of arrays (no I/O), so ``plan`` and ``evaluate`` reduce a task log's motion the
same way ingest reduces a demonstration. Order: undistort the points (the markers are found on
the raw frames), fill gaps in the undistorted pixels, smooth (paper V-C, 0.5 px), triangulate.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tpi_logs.errors import LogError
from tpi_logs.ingest.notes import Note
from tpi_logs.template import CAMERAS, StereoCalibration
from tpi_logs.vision.markers import Gap, fill_gaps
from tpi_logs.vision.smoothing import KERNEL_S, SMOOTHING_PX, smooth_path
from tpi_logs.vision.stereo import triangulate
from tpi_logs.vision.undistort import undistort_points
from tpi_logs.vision.units import rectified_scale

MAX_EPIPOLAR_PX = 2.0
"""A marker's rows in the two rectified images differ by more than 2 px (reference pixels,
``vision.units.rectified_scale``): one of them is wrong."""

NEVER_FOUND = "markers never found (start unknown)"
"""The label of a non-essential marker that a task scene lacks (NaN in its start)."""

MAX_GAP_S = 0.25
"""Gaps of at most 0.25 s are interpolated (5 frames at 20 Hz, 15 at 60 Hz: ``gap_frames``);
longer ones are bridged too, and reported."""


def gap_frames(stamps: np.ndarray, max_gap_s: float = MAX_GAP_S) -> int:
    """The longest gap in frames that ``max_gap_s`` allows at the frame period of ``stamps``."""
    steps = np.diff(np.asarray(stamps, dtype=np.int64))
    steps = steps[steps > 0]
    if not steps.size:
        return 0
    return int(np.floor(max_gap_s / (np.median(steps) * 1e-9) + 1e-9))


@dataclass
class Track:
    """The tracked markers of a motion: per-camera pixel paths, 3-D path, reprojection error."""

    stamps: np.ndarray  # (p,) int64 ns
    marker_names: tuple[str, ...]
    paths: dict[str, np.ndarray]  # per camera (p, m, 2) undistorted rectified px, smoothed
    path_3d: np.ndarray  # (p, m, 3) metres, left optical frame (NaN: a non-essential marker lost)
    reprojection_error: np.ndarray  # (p, m) px, mean over both cameras
    gaps: dict[str, list[Gap]]  # per camera, every gap found (filled or bridged)


def pause_notes(stamps: np.ndarray, max_gap_s: float = MAX_GAP_S) -> list[Note]:
    """A warning for each step between consecutive stereo pairs longer than ``max_gap_s`` and
    than two frame periods: the cameras stopped, or the clock stepped (chrony or ntpd setting it
    while recording moves header stamps and log times alike). Either way the template keeps
    that time; only the recording can tell which it was."""
    stamps = np.asarray(stamps, dtype=np.int64)
    steps = np.diff(stamps)
    positive = steps[steps > 0]
    if not positive.size:
        return []
    period = float(np.median(positive)) * 1e-9
    limit = max(max_gap_s, 2 * period)
    notes = []
    for i in np.flatnonzero(steps * 1e-9 > limit):
        t = (stamps[i] - stamps[0]) * 1e-9
        notes.append(
            Note(
                f"pauses longer than {max_gap_s:g} s between stereo frames",
                f"no stereo frames for {steps[i] * 1e-9:.2f} s after {t:.2f} s (the frame period "
                f"is {period * 1e3:.0f} ms): the cameras stopped or the clock stepped; the "
                "template keeps that time",
            )
        )
    return notes


def _gap_note(camera: str, gap: Gap, stamps: np.ndarray, max_gap: int) -> Note:
    t = (stamps[gap.start] - stamps[0]) * 1e-9
    return Note(
        f"marker gaps longer than {max_gap} frames bridged",
        f"{gap.marker} not found by the {camera} camera for {gap.length} frames from {t:.2f} s "
        f"(longer than {max_gap}): bridged by linear interpolation",
    )


SMOOTH_WINDOW = 256
"""Frames smoothed at once. The RBF fit costs O(n^3) time and O(n^2) memory in its length, so a
long log is smoothed in overlapping windows (at least 32 frames and 10 kernel widths of overlap
on each side make the seams invisible) and every window keeps the 0.5 px bound on its own."""
_OVERLAP = 32
_OVERLAP_KERNELS = 10


def smooth_long(
    path: np.ndarray, smoothing_px: float = SMOOTHING_PX, times: np.ndarray | None = None
) -> np.ndarray:
    """``smooth_path`` over windows of ``SMOOTH_WINDOW`` frames, stitched at their centres.

    ``times`` (p,) are the frames' stamps in seconds (see ``smooth_path``)."""
    n = len(path)
    if n <= SMOOTH_WINDOW:
        return smooth_path(path, smoothing_px=smoothing_px, times=times)
    overlap, window = _OVERLAP, SMOOTH_WINDOW
    if times is not None:
        period = float(np.median(np.diff(times)))
        overlap = max(_OVERLAP, int(np.ceil(_OVERLAP_KERNELS * KERNEL_S / period)))
        window = max(SMOOTH_WINDOW, 4 * overlap)
    if n <= window:
        return smooth_path(path, smoothing_px=smoothing_px, times=times)
    out = np.empty_like(path, dtype=np.float64)
    step = window - 2 * overlap
    for start in range(0, n, step):
        lo, hi = max(start - overlap, 0), min(start + step + overlap, n)
        lo = max(min(lo, hi - window), 0)  # equal window lengths share one basis
        stop = min(start + step, n)
        at = None if times is None else times[lo:hi]
        out[start:stop] = smooth_path(path[lo:hi], smoothing_px=smoothing_px, times=at)[
            start - lo : stop - lo
        ]
    return out


def stereo_consistent(
    left: np.ndarray, right: np.ndarray, *, max_dy: float = MAX_EPIPOLAR_PX
) -> tuple[np.ndarray, np.ndarray, int]:
    """Drop (NaN in both cameras) detections off the epipolar line or with negative disparity.

    In rectified images a real marker lies on the same row in both cameras and further left in
    the right image; a detection that breaks this is a look-alike in one of the two.
    """
    ok = (np.abs(left[..., 1] - right[..., 1]) <= max_dy) & (left[..., 0] > right[..., 0])
    both = np.isfinite(left).all(-1) & np.isfinite(right).all(-1)
    bad = both & ~ok
    left, right = left.copy(), right.copy()
    left[bad] = np.nan
    right[bad] = np.nan
    return left, right, int(bad.sum())


def _seen(
    path: Path,
    pixels: dict[str, np.ndarray],
    marker_names: tuple[str, ...],
    essential: Collection[str] | None,
) -> tuple[dict[str, np.ndarray], list[Note]]:
    """Per camera, the markers it ever finds; one that is never found is an error if essential.

    A non-essential marker never found (e.g. the elbow hidden for a whole task scene at rest)
    gives a warning and stays NaN in that camera.
    """
    needed = [essential is None or n in essential for n in marker_names]
    seen, notes = {}, []
    for camera in CAMERAS:
        found = np.isfinite(pixels[camera]).all(axis=-1).any(axis=0)
        never = [n for n, f, e in zip(marker_names, found, needed, strict=True) if not (f or e)]
        lost = [n for n, f, e in zip(marker_names, found, needed, strict=True) if e and not f]
        if lost:
            raise LogError(path, f"marker never found: {', '.join(lost)} (by the {camera} camera)")
        notes += [
            Note(
                NEVER_FOUND,
                f"{n} never found by the {camera} camera: its start there is unknown (NaN)",
            )
            for n in never
        ]
        seen[camera] = found
    return seen, notes


def track_of(
    path: Path,
    stamps: np.ndarray,
    markers: dict[str, np.ndarray],
    calibration: StereoCalibration,
    marker_names: tuple[str, ...],
    *,
    rectified: bool = False,
    max_gap: int | None = None,
    smoothing_px: float | None = None,
    essential: Collection[str] | None = None,
) -> tuple[Track, list[Note]]:
    """The ``Track`` of per-camera marker pixels ``(p, m, 2)`` (raw unless ``rectified``).

    Gaps up to ``max_gap`` frames (None: ``MAX_GAP_S`` at the frame rate of ``stamps``) are
    interpolated over the stamps; longer ones are bridged too (a template
    needs a whole path) and each one is returned as a warning, as is each pause between stereo
    pairs (``pause_notes``). An ``essential`` marker (all
    when None) that one camera never finds, or that never triangulates, raises ``LogError``
    naming it (and the camera); any other such marker is a warning and NaN in the track.
    ``smoothing_px`` (default ``SMOOTHING_PX``) and the epipolar tolerance are reference
    pixels, scaled to the left camera's rectified pixels (``vision.units.rectified_scale``).
    """
    cams = calibration.cameras
    seconds = (np.asarray(stamps, np.int64) - (stamps[0] if len(stamps) else 0)) * 1e-9
    max_gap = gap_frames(stamps) if max_gap is None else max_gap
    scale = rectified_scale(cams["left"])
    smoothing_px = (SMOOTHING_PX if smoothing_px is None else smoothing_px) * scale
    paths: dict[str, np.ndarray] = {}
    gaps: dict[str, list[Gap]] = {}
    pixels = {
        c: markers[c] if rectified else undistort_points(markers[c], cams[c]) for c in CAMERAS
    }
    pixels["left"], pixels["right"], dropped = stereo_consistent(
        pixels["left"], pixels["right"], max_dy=MAX_EPIPOLAR_PX * scale
    )
    notes: list[Note] = pause_notes(stamps)
    if dropped:
        notes.append(
            Note(
                "marker detections off the epipolar line dropped",
                f"{dropped} marker detections off the epipolar line were dropped",
                dropped,
            )
        )
    seen, unseen = _seen(path, pixels, marker_names, essential)
    notes += unseen
    for camera in CAMERAS:
        names = tuple(n for n, s in zip(marker_names, seen[camera], strict=True) if s)
        filled, found = fill_gaps(pixels[camera][:, seen[camera]], max_gap, names, seconds)
        long = [g for g in found if not g.filled]
        if long:
            filled, _ = fill_gaps(filled, len(stamps), names, seconds)
            notes += [_gap_note(camera, g, stamps, max_gap) for g in long]
        gaps[camera] = found
        paths[camera] = np.full_like(pixels[camera], np.nan)
        paths[camera][:, seen[camera]] = smooth_long(filled, smoothing_px, seconds)
    path_3d, error = triangulate(paths["left"], paths["right"], calibration)
    failed = ~np.isfinite(path_3d).all(axis=-1)
    known = seen["left"] & seen["right"]
    never = [marker_names[j] for j in np.flatnonzero(known & failed.all(axis=0))]
    lost = [n for n in never if essential is None or n in essential]
    if lost:
        raise LogError(path, f"marker never triangulates in front of the cameras: {lost}")
    notes += [
        Note(
            NEVER_FOUND,
            f"{n} never triangulates in front of the cameras: its 3-D start is unknown (NaN)",
        )
        for n in never
    ]
    known &= ~np.isin(marker_names, never)
    partly = known & failed.any(axis=0)
    if partly.any():
        steps = seconds
        for j in np.flatnonzero(partly):
            ok = ~failed[:, j]
            for d in range(3):
                path_3d[~ok, j, d] = np.interp(steps[~ok], steps[ok], path_3d[ok, j, d])
        bad = int(failed[:, partly].sum())
        notes.append(
            Note(
                "marker positions interpolated in 3-D",
                f"{bad} marker positions do not triangulate (their two cameras "
                "disagree, e.g. over a bridged gap): interpolated in 3-D",
                bad,
            )
        )
    track = Track(np.asarray(stamps, np.int64), marker_names, paths, path_3d, error, gaps)
    return track, notes


def motion_onset(track: Track, *, threshold_px: float = 2.0, hand: int = -1) -> int | None:
    """First step at which the hand has moved ``threshold_px`` (px of the track) from its start."""
    moved = np.max(
        [np.linalg.norm(p[:, hand] - p[0, hand], axis=1) for p in track.paths.values()], axis=0
    )
    beyond = np.flatnonzero(moved > threshold_px)
    return int(beyond[0]) if beyond.size else None
