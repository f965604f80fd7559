"""Pixels of the world: marker discs on their ground truth, SIFT texture, colours, determinism."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
import pytest

from tpi_logs.sample.record import encode_jpeg
from tpi_logs.sample.render import MARKER_RGB, Label, Renderer, draw_arm, render
from tpi_logs.sample.world import EXPERIMENTS, make_demonstration


def jpeg(rgb: np.ndarray) -> np.ndarray:
    """The frame as the logs carry it: JPEG-encoded by the recorder, decoded back."""
    return cv2.cvtColor(cv2.imdecode(encode_jpeg(rgb), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def centroid(image: np.ndarray, near: np.ndarray, colour: tuple[int, int, int]) -> np.ndarray:
    """Centroid of the pixels of ``colour``'s chromaticity in a window around ``near``."""
    x0, y0 = (np.floor(near) - 16).astype(int)
    win = image[max(y0, 0) : y0 + 33, max(x0, 0) : x0 + 33].astype(float)
    col = np.asarray(colour, float)
    chroma = win / np.maximum(win.sum(-1, keepdims=True), 1.0)
    mask = np.linalg.norm(chroma - col / col.sum(), axis=-1) < 0.12
    mask &= win.sum(-1) > 0.5 * col.sum()
    ys, xs = np.nonzero(mask)
    assert len(xs) >= 5
    return np.array([xs.mean() + max(x0, 0), ys.mean() + max(y0, 0)])


@dataclass(frozen=True)
class Seen:
    """A rendered frame as the logs carry it (JPEG bytes) with its ground-truth marker pixels
    (4, 2) and visibility (4,); read-only."""

    jpeg: np.ndarray
    gt: np.ndarray
    visible: np.ndarray

    def image(self) -> np.ndarray:
        """The frame JPEG-decoded back to RGB."""
        return cv2.cvtColor(cv2.imdecode(self.jpeg, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


SEEN_SUBJECTS, SEEN_STEP = (2, 11), 4
"""The frames the marker tests check: subjects 2 and 11, every 4th frame, both cameras."""


@pytest.fixture(scope="module")
def seen() -> Callable[[int], list[Seen]]:
    """``seen(experiment)``: the frames of ``SEEN_SUBJECTS`` in ``experiment`` (every
    ``SEEN_STEP``-th, both cameras), rendered and JPEG-encoded once per module for every test
    that checks the markers on them (each only reads them)."""
    made: dict[int, list[Seen]] = {}

    def frames(experiment: int) -> list[Seen]:
        if experiment not in made:
            out = []
            for subject in SEEN_SUBJECTS:
                demo = make_demonstration(experiment, subject)
                renderer = Renderer(demo)
                for frame in range(0, demo.frames, SEEN_STEP):
                    for camera in ("left", "right"):
                        image, gt, visible = renderer.render(frame, camera)
                        arrays = (encode_jpeg(image), gt, visible)
                        for array in arrays:
                            array.flags.writeable = False
                        out.append(Seen(*arrays))
            made[experiment] = out
        return made[experiment]

    return frames


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_marker_centroids_on_ground_truth_after_jpeg(experiment: int, seen) -> None:
    errors = []
    for frame in seen(experiment):
        image = frame.image()
        for m in np.flatnonzero(frame.visible):
            errors.append(np.linalg.norm(centroid(image, frame.gt[m], MARKER_RGB[m]) - frame.gt[m]))
    assert len(errors) > 100
    assert max(errors) < 0.5, f"max {max(errors):.3f} px"


def test_occluded_markers_are_flagged() -> None:
    """Markers behind a nearer link are flagged (conservatively: any overlap); many are hidden."""
    flagged = hidden = 0
    for experiment in EXPERIMENTS:
        for subject in (1, 6, 11):
            demo = make_demonstration(experiment, subject)
            for frame in range(0, demo.frames, 2):
                for camera in ("left", "right"):
                    image = np.zeros((240, 320, 3), np.uint8)
                    gt, visible = draw_arm(image, demo.markers[frame], camera)
                    for m in np.flatnonzero(~visible):
                        x, y = np.round(gt[m]).astype(int)
                        flagged += 1
                        hidden += np.abs(image[y, x].astype(int) - MARKER_RGB[m]).max() > 40
    assert flagged > 20 and hidden > 0.3 * flagged


def test_markers_outside_the_image_are_not_visible() -> None:
    demo = make_demonstration(1, 1)
    image = np.zeros((240, 320, 3), np.uint8)
    _, visible = draw_arm(image, demo.markers[0] + [0.6, 0.0, 0.0], "left")
    assert not visible.any()


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_target_texture_gives_sift_keypoints_in_both_cameras(experiment: int) -> None:
    sift = cv2.SIFT_create()
    for subject in (1, 8, 15):
        demo = make_demonstration(experiment, subject)
        renderer = Renderer(demo)
        for camera in ("left", "right"):
            image = cv2.cvtColor(jpeg(renderer.render(0, camera)[0]), cv2.COLOR_RGB2GRAY)
            labels = renderer.static[camera].labels
            on_target = [
                labels[round(k.pt[1]), round(k.pt[0])] == Label.TARGET for k in sift.detect(image)
            ]
            assert sum(on_target) >= 10, (experiment, subject, camera, sum(on_target))


def test_only_markers_strip_and_patch_are_saturated() -> None:
    demo = make_demonstration(5, 1)
    view = Renderer(demo).static["left"]
    hsv = cv2.cvtColor(view.image, cv2.COLOR_RGB2HSV)
    saturated = (hsv[..., 1] > 100) & (hsv[..., 2] > 60)
    assert not saturated[view.labels != Label.STRIP].any()
    assert saturated[view.labels == Label.STRIP].mean() > 0.9
    assert view.image[view.labels == Label.PATCH].max() < 40
    assert (view.labels == Label.PATCH).sum() > 30


def test_background_is_far_and_task_frames_are_demo_frames() -> None:
    demo = make_demonstration(1, 3)
    renderer = Renderer(demo)  # render(demo, ...) is Renderer(demo).render(...): one cast
    view = renderer.static["left"]
    assert view.depth[view.labels == Label.WALL].min() > 1.2
    assert view.depth[view.labels == Label.TARGET].max() < 0.6
    task = Renderer(demo.task())
    for frame in (0, demo.rest_frames - 1):
        assert np.array_equal(task.render(frame, "right")[0], renderer.render(frame, "right")[0])
    assert np.array_equal(render(demo, 2, "left")[0], renderer.render(2, "left")[0])
    assert not np.array_equal(renderer.render(1, "left")[0], renderer.render(2, "left")[0])  # noise


def test_the_project_marker_detector_finds_every_visible_marker(seen) -> None:
    """The world works with the real downstream step: vision's colour segmentation on JPEG (the
    frames the centroid test checks, ``seen``)."""
    from tpi_logs.vision.markers import detect_markers

    errors = []
    for experiment in EXPERIMENTS:
        for frame in seen(experiment):
            found = detect_markers(frame.image())
            errors += list(np.linalg.norm(found[frame.visible] - frame.gt[frame.visible], axis=1))
    errors = np.array(errors)
    assert len(errors) > 500 and not np.isnan(errors).any()
    assert np.median(errors) < 0.1 and errors.max() < 0.75
