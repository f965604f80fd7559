import cv2
import numpy as np
import pytest

from tests.factories import camera
from tpi_logs.template import Calibration
from tpi_logs.vision.undistort import _pinhole, distort_points, undistort_image, undistort_points


def test_round_trip_strong_distortion(fisheye_like):
    rng = np.random.default_rng(0)
    rectified = rng.uniform([0, 0], [320, 240], (5000, 2))
    raw = distort_points(rectified, fisheye_like)
    assert np.abs(raw - rectified).max() > 10  # the distortion is strong
    back = undistort_points(raw, fisheye_like)
    assert np.linalg.norm(back - rectified, axis=1).max() < 0.01
    raw2 = rng.uniform([0, 0], [320, 240], (5000, 2))
    again = distort_points(undistort_points(raw2, fisheye_like), fisheye_like)
    assert np.linalg.norm(again - raw2, axis=1).max() < 0.01


def test_undistort_matches_projection(rig):
    """A 3-D point projected through the lens (raw) undistorts to its P projection."""
    X = np.array([[0.05, -0.03, 0.5], [-0.2, 0.1, 0.8]])
    for cal, shift in ((rig.left, 0.0), (rig.right, rig.baseline)):
        raw, _ = cv2.projectPoints(X - [shift, 0, 0], np.zeros(3), np.zeros(3), cal.K, cal.D)
        h = X @ cal.P[:, :3].T + cal.P[:, 3]
        expected = h[:, :2] / h[:, 2:]
        assert np.allclose(undistort_points(raw.reshape(-1, 2), cal), expected, atol=1e-6)


def test_raw_pixels_beyond_the_lens_fold_are_nan():
    """k1 = -0.38 folds over before the raw corners: those cannot be undistorted."""
    cal = camera([-0.38, 0.16, 1e-3, -8e-4, -0.03])
    out = undistort_points(np.array([[0.0, 0.0], [160.0, 120.0], [319.0, 239.0]]), cal)
    assert np.isnan(out[[0, 2]]).all() and np.isfinite(out[1]).all()


def test_nan_in_nan_out_and_shape(fisheye_like):
    pts = np.array([[[10.0, 20.0], [np.nan, np.nan]], [[160.0, 120.0], [300.0, np.nan]]])
    out = undistort_points(pts, fisheye_like)
    assert out.shape == pts.shape
    assert np.isnan(out[0, 1]).all() and np.isnan(out[1, 1]).all()
    assert np.isfinite(out[0, 0]).all() and np.isfinite(out[1, 0]).all()
    assert np.isnan(distort_points(out, fisheye_like)[1, 1]).all()


def test_undistort_image_moves_a_dot_where_the_points_go(fisheye_like):
    raw_dot = np.array([40.0, 50.0])
    image = np.zeros((240, 320, 3), np.uint8)
    cv2.circle(image, (40, 50), 3, (255, 255, 255), -1)
    rectified = undistort_image(image, fisheye_like)
    ys, xs = np.nonzero(rectified[..., 0] > 127)
    found = np.array([xs.mean(), ys.mean()])
    assert np.linalg.norm(found - undistort_points(raw_dot, fisheye_like)) < 0.7


def _equidistant() -> Calibration:
    K = np.array([[205.0, 0, 161.3], [0, 204.2, 119.2], [0, 0, 1]])
    P = np.array([[190.0, 0, 160, 0], [0, 190.0, 120, 0], [0, 0, 1, 0]])
    R = cv2.Rodrigues(np.array([0.01, -0.02, 0.005]))[0]
    return Calibration(320, 240, K, np.array([-0.05, 0.01, -0.004, 0.001]), R, P, "equidistant")


def test_equidistant_lenses_go_through_the_fisheye_model():
    """A 3-D point through cv2.fisheye (raw) undistorts to its R, P projection, and back."""
    cal = _equidistant()
    X = np.array([[0.05, -0.03, 0.5], [-0.2, 0.1, 0.8], [0.3, 0.2, 0.6]])
    raw, _ = cv2.fisheye.projectPoints(X.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), cal.K, cal.D)
    h = (X @ cal.R.T) @ cal.P[:, :3].T
    expected = h[:, :2] / h[:, 2:]
    got = undistort_points(raw.reshape(-1, 2), cal)
    np.testing.assert_allclose(got, expected, atol=1e-6)
    np.testing.assert_allclose(distort_points(got, cal), raw.reshape(-1, 2), atol=1e-6)
    plumb = Calibration(320, 240, cal.K, np.r_[cal.D, 0.0], cal.R, cal.P)  # the same numbers
    assert np.abs(undistort_points(raw.reshape(-1, 2), plumb) - expected).max() > 0.5


def test_undistort_image_of_an_equidistant_lens_moves_a_dot_where_the_points_go():
    cal = _equidistant()
    image = np.zeros((240, 320, 3), np.uint8)
    cv2.circle(image, (60, 70), 3, (255, 255, 255), -1)
    ys, xs = np.nonzero(undistort_image(image, cal)[..., 0] > 127)
    found = np.array([xs.mean(), ys.mean()])
    assert np.linalg.norm(found - undistort_points(np.array([60.0, 70.0]), cal)) < 0.7


@pytest.mark.parametrize(
    "D",
    [
        [-0.26, 0.065, 4e-4, -3e-4, 0.0],  # the sample rig's plumb_bob
        [-0.38, 0.16, 1e-3, -8e-4, -0.03],
        [0.4, -0.2, 2e-3, 1e-3, 0.05, 0.3, -0.1, 0.02],  # rational_polynomial
        [0.1, -0.05, 1e-3, 2e-3, 0.01, 0.02, -0.01, 0.005, 1e-3, -2e-3, 3e-4, 1e-4],  # prism
        [0.0, 0.0, 0.0, 0.0, 0.0],
    ],
)
def test_pinhole_distortion_is_opencvs_bit_for_bit(D: list[float]) -> None:
    """The numpy twin of cv2.projectPoints gives the very same float64 pixels, z = 0 included."""
    cal = camera(D)
    rng = np.random.default_rng(len(D))
    rays = rng.normal(size=(20000, 3)) * [0.4, 0.3, 0.2] + [0, 0, 1]
    rays[:3] = [[0.0, 0.0, 1.0], [-0.0, 0.1, 0.5], [0.2, -0.1, 0.0]]
    expected, _ = cv2.projectPoints(rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), cal.K, cal.D)
    got = _pinhole(rays, cal.K, cal.D)
    assert np.array_equal(got, expected.reshape(-1, 2))


def test_a_tilted_sensor_goes_to_opencv() -> None:
    cal = camera([0.1, -0.05, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.01, -0.02])
    rays = np.array([[0.1, 0.05, 1.0], [-0.2, 0.1, 0.8]])
    expected, _ = cv2.projectPoints(rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), cal.K, cal.D)
    assert np.array_equal(_pinhole(rays, cal.K, cal.D), expected.reshape(-1, 2))
