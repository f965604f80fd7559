"""The detectors on the sample world's rendered frames, against its ground truth."""

import numpy as np

from tpi_logs.sample.render import Renderer
from tpi_logs.sample.world import make_demonstration, to_camera
from tpi_logs.sample.world import project as project_raw
from tpi_logs.template import CAMERAS, Role
from tpi_logs.vision.features import scene_features
from tpi_logs.vision.markers import detect_markers, detect_patch
from tpi_logs.vision.stereo import triangulate
from tpi_logs.vision.undistort import undistort_points


def test_markers_and_their_3d_on_rendered_frames():
    demo = make_demonstration(5, 3, seed=0)
    renderer = Renderer(demo)
    errors_2d, errors_3d = [], []
    for frame in range(0, demo.frames, 6):
        found, visible = {}, {}
        for cam in CAMERAS:
            image, truth, visible[cam] = renderer.render(frame, cam)
            found[cam] = detect_markers(image)
            e = np.linalg.norm(found[cam] - truth, axis=1)
            assert np.isfinite(e[visible[cam]]).all()
            errors_2d.extend(e[visible[cam]])
        both = visible["left"] & visible["right"]
        cals = (demo.calibration.left, demo.calibration.right)
        left, right = (
            undistort_points(found[c], cal) for c, cal in zip(CAMERAS, cals, strict=True)
        )
        points, _ = triangulate(left, right, demo.calibration)
        errors_3d.extend(np.linalg.norm(points[both] - demo.markers[frame][both], axis=1))
    assert len(errors_2d) > 30
    assert np.median(errors_2d) < 0.5
    assert np.median(errors_3d) < 0.005  # metres


def test_patch_and_scene_roles_on_the_rendered_scene():
    demo = make_demonstration(5, 3, seed=0)
    renderer = Renderer(demo)
    images = {cam: renderer.render(0, cam)[0] for cam in CAMERAS}
    for cam in CAMERAS:
        patch = detect_patch(images[cam])
        truth = project_raw(to_camera(demo.scene.patch.centre), cam)
        assert patch is not None and np.linalg.norm(patch.centre - truth) < 1.0
    features, points = scene_features(
        images["left"], images["right"], demo.calibration,
        goal_3d=demo.grasp, waypoints_3d=demo.waypoint, arm_3d=demo.markers[0],
    )  # fmt: skip
    roles = features["left"].roles
    targets = points[roles == Role.TARGET]
    assert len(targets) >= 5
    assert (np.linalg.norm(targets - demo.grasp, axis=1) < 0.15).all()
    assert (points[np.isfinite(points).all(axis=1)][:, 2] > 1.0).any()  # the wall is seen ...
    assert not (targets[:, 2] > 1.0).any()  # ... and never a target
