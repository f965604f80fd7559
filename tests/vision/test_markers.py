import functools

import cv2
import numpy as np
import pytest

from tests.vision.drawing import background, draw_disc, finish
from tpi_logs.errors import TpiError
from tpi_logs.template import MARKERS
from tpi_logs.vision.markers import (
    DEFAULT_MARKER_CLASSES,
    MARKER_RGB,
    ColourClass,
    detect_markers,
    detect_patch,
    fill_gaps,
)


def _frames(jpeg, radius, n=25, seed=0):
    """Frames with the four markers at random sub-pixel centres; yields (image, centres)."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        image = background(rng)
        centres = np.array([[60.0 + 65 * k, 120.0] for k in range(4)])
        centres += rng.uniform(-25, 25, (4, 2))
        for k, name in enumerate(MARKERS):
            draw_disc(image, centres[k], radius, MARKER_RGB[name], rng.uniform(0.6, 1.0))
        yield finish(image, rng, 3.0, jpeg), centres


@pytest.mark.parametrize(
    ("jpeg", "radius", "limit"), [(None, 2.5, 0.15), (90, 2.5, 0.3), (80, 3.5, 0.35)]
)
def test_sub_pixel_centroids(jpeg, radius, limit):
    errors = np.concatenate(
        [np.linalg.norm(detect_markers(img) - c, axis=1) for img, c in _frames(jpeg, radius)]
    )
    assert np.isfinite(errors).all()
    assert np.median(errors) < limit
    assert np.percentile(errors, 95) < 2 * limit + 0.3


@functools.cache
def _enlarged_frames() -> tuple[np.ndarray, ...]:
    """The frames both factors enlarge, drawn once (read-only: a test cannot change them)."""
    frames = tuple(img for img, _ in _frames(90, 2.5, n=10, seed=4))
    for img in frames:
        img.flags.writeable = False
    return frames


@pytest.mark.parametrize("factor", [2, 3])
def test_an_enlarged_image_gives_the_enlarged_positions(factor):
    """Pixels repeated ``factor`` times hold the same information: the positions are the
    original's times ``factor`` (+ (factor - 1) / 2 of pixel centres) to 0.003 px (measured
    0.0024: what is left is the full-coverage percentile's interpolation between ranks, over n
    pixels or factor^2 n). The margin and ring are grown on the reference grid; grown as a disc
    of scaled radius on the image grid they missed this by 0.04 px (JPEG ringing at its edge)."""
    worst = 0.0
    for img in _enlarged_frames():
        big = np.ascontiguousarray(np.repeat(np.repeat(img, factor, 0), factor, 1))
        back = (detect_markers(big) - (factor - 1) / 2) / factor
        worst = max(worst, float(np.max(np.abs(back - detect_markers(img)))))
    assert worst < 0.003


def test_beats_the_plain_component_centroid():
    """The coverage weighting matters: the thresholded component's own centroid is worse."""
    ours, plain = [], []
    for img, centres in _frames(None, 2.5, n=10, seed=1):
        ours.append(np.linalg.norm(detect_markers(img) - centres, axis=1))
        yuv = cv2.cvtColor(img, cv2.COLOR_RGB2YUV)
        for k, cls in enumerate(DEFAULT_MARKER_CLASSES):
            ys, xs = np.nonzero(cls.mask(yuv))
            plain.append(np.linalg.norm([xs.mean() - centres[k, 0], ys.mean() - centres[k, 1]]))
    assert np.median(np.concatenate(ours)) < 0.75 * np.median(plain)


def test_occluded_marker_is_nan_and_background_has_no_markers():
    rng = np.random.default_rng(2)
    image = background(rng)
    draw_disc(image, np.array([100.3, 80.7]), 3.0, MARKER_RGB["wrist"], 0.9)
    found = detect_markers(finish(image, rng, 3.0, None))
    wrist = MARKERS.index("wrist")
    assert np.linalg.norm(found[wrist] - [100.3, 80.7]) < 0.2
    assert np.isnan(np.delete(found, wrist, axis=0)).all()


def test_colour_class_box_holds_shaded_colour():
    cls = ColourClass.around("x", (220, 40, 40), shade=(0.5, 1.0))
    pixels = (np.array([[220, 40, 40]]) * np.linspace(0.5, 1.0, 11)[:, None]).astype(np.uint8)
    yuv = cv2.cvtColor(pixels[None], cv2.COLOR_RGB2YUV)
    assert (cls.mask(yuv) == 255).all()
    grey = cv2.cvtColor(np.full((1, 1, 3), 128, np.uint8), cv2.COLOR_RGB2YUV)
    assert (cls.mask(grey) == 0).all()


def test_fill_gaps_interpolates_short_and_reports_long():
    p = 30
    t = np.arange(p, dtype=float)
    truth = np.stack([np.stack([t * (k + 1), 2 * t + k], axis=1) for k in range(4)], axis=1)
    track = truth.copy()
    track[5:8, 1] = np.nan  # short interior gap: filled exactly (linear motion)
    track[10:20, 2] = np.nan  # long gap: reported, left NaN
    track[:2, 3] = np.nan  # short gap at the start: the nearest found position
    filled, gaps = fill_gaps(track, max_gap=4)
    assert np.allclose(filled[5:8, 1], truth[5:8, 1])
    assert np.isnan(filled[10:20, 2]).all()
    assert np.allclose(filled[:2, 3], truth[2, 3])
    assert [(g.marker, g.start, g.stop, g.filled) for g in gaps] == [
        ("elbow", 5, 8, True),
        ("wrist", 10, 20, False),
        ("hand", 0, 2, True),
    ]
    assert np.array_equal(track[np.isfinite(track)], filled[np.isfinite(track)])  # input kept


def test_never_found_marker_is_an_error_naming_it():
    track = np.zeros((10, 4, 2))
    track[:, 2] = np.nan
    with pytest.raises(TpiError, match="wrist"):
        fill_gaps(track, max_gap=3)


def test_detect_patch_on_the_table_not_on_a_textured_border():
    rng = np.random.default_rng(3)
    yy, xx = np.mgrid[0:240, 0:320]
    table = (150.0 + 0.1 * xx - 0.05 * yy)[..., None] * np.array([1.05, 1.0, 0.92])  # shaded
    image = table.copy()
    image[:40, :60] = 20.0  # a dark poster shape at the image border
    image[100:140, 40:70:4] = 25.0  # dark stripes on a textured object
    image[150:160, 250:262] = 20.0  # too small
    corners = np.array([[180.0, 90.0], [204.0, 91.0], [203.0, 110.0], [179.0, 109.0]])
    canvas = np.zeros((240 * 8, 320 * 8), np.uint8)
    cv2.fillPoly(canvas, [np.round((corners + 0.5) * 8 - 0.5).astype(np.int32)], 255)
    alpha = cv2.resize(canvas.astype(float) / 255, (320, 240), interpolation=cv2.INTER_AREA)
    image = alpha[..., None] * 16.0 + (1 - alpha[..., None]) * image
    patch = detect_patch(finish(image, rng, 2.0, None))
    assert patch is not None
    assert np.linalg.norm(patch.centre - corners.mean(axis=0)) < 0.5
    assert 20 < patch.diameter < 28
    assert detect_patch(finish(table, rng, 2.0, None)) is None
