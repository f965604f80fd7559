"""Pixels of the world: marker discs on their ground truth, SIFT texture, colours, determinism."""

from __future__ import annotations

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


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_marker_centroids_on_ground_truth_after_jpeg(experiment: int) -> None:
    errors = []
    for subject in (2, 11):
        demo = make_demonstration(experiment, subject)
        renderer = Renderer(demo)
        for frame in range(0, demo.frames, 4):
            for camera in ("left", "right"):
                image, gt, visible = renderer.render(frame, camera)
                image = jpeg(image)
                for m in np.flatnonzero(visible):
                    errors.append(np.linalg.norm(centroid(image, gt[m], MARKER_RGB[m]) - gt[m]))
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


def test_the_project_marker_detector_finds_every_visible_marker() -> None:
    """The world works with the real downstream step: vision's colour segmentation on JPEG."""
    from tpi_logs.vision.markers import detect_markers

    errors = []
    for experiment in EXPERIMENTS:
        demo = make_demonstration(experiment, 12)
        renderer = Renderer(demo)
        for frame in range(0, demo.frames, 3):
            for camera in ("left", "right"):
                image, gt, visible = renderer.render(frame, camera)
                found = detect_markers(jpeg(image))
                errors += list(np.linalg.norm(found[visible] - gt[visible], axis=1))
    errors = np.array(errors)
    assert len(errors) > 500 and not np.isnan(errors).any()
    assert np.median(errors) < 0.1 and errors.max() < 0.75
