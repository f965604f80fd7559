import cv2
import numpy as np

from tpi_logs.template import Role
from tpi_logs.vision.features import assign_roles, extract_features
from tpi_logs.vision.stereo import best_matches, descriptor_distances


def match_features(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ratio-test (0.75), mutual nearest-neighbour matches of two descriptor sets."""
    return best_matches(descriptor_distances(a, b), ratio=0.75, mutual=True)


def _texture(seed: int) -> np.ndarray:
    """A low-saturation texture of random rectangles and discs on grey, RGB (240, 320, 3)."""
    rng = np.random.default_rng(seed)
    image = np.full((240, 320, 3), 128, np.uint8)
    for _ in range(120):
        grey = int(rng.integers(20, 235))
        colour = tuple(int(np.clip(grey + rng.integers(-12, 12), 0, 255)) for _ in range(3))
        x, y = int(rng.integers(0, 320)), int(rng.integers(0, 240))
        if rng.random() < 0.5:
            cv2.circle(image, (x, y), int(rng.integers(3, 14)), colour, -1, cv2.LINE_AA)
        else:
            w, h = rng.integers(4, 24, 2)
            cv2.rectangle(image, (x, y), (x + int(w), y + int(h)), colour, -1)
    return image


def test_sift_matching_finds_a_rotated_translated_texture(pinhole):
    template = _texture(0)
    A = cv2.getRotationMatrix2D((160.0, 120.0), 20.0, 1.0)
    A[:, 2] += [12.0, -7.0]
    task = cv2.warpAffine(template, A, (320, 240), borderValue=(128, 128, 128))
    tp, td, traw = extract_features(template, pinhole)
    kp, kd, _ = extract_features(task, pinhole)
    assert np.allclose(tp, traw)  # no distortion: undistorted == raw
    assert td.dtype == np.float32 and td.shape == (len(tp), 128)
    i, j = match_features(td, kd)
    assert len(i) >= 30
    expected = tp[i] @ A[:, :2].T + A[:, 2]
    error = np.linalg.norm(kp[j] - expected, axis=1)
    assert np.mean(error < 1.5) > 0.9


def test_unrelated_textures_barely_match(pinhole):
    _, a, _ = extract_features(_texture(1), pinhole)
    _, b, _ = extract_features(_texture(2), pinhole)
    i, _ = match_features(a, b)
    assert len(i) < 0.1 * min(len(a), len(b))


def test_mask_limits_detection(pinhole):
    mask = np.zeros((240, 320), np.uint8)
    mask[:, :160] = 1
    _, _, raw = extract_features(_texture(3), pinhole, mask=mask)
    assert len(raw) > 0 and raw[:, 0].max() < 165


def test_role_rule():
    goal = np.array([0.0, 0.05, 0.5])
    arm = np.array([[0.3, -0.1, 0.6], [0.25, 0.0, 0.55], [0.2, 0.05, 0.45], [0.18, 0.06, 0.42]])
    waypoint = np.array([[0.1, 0.06, 0.48]])
    points = np.array(
        [
            [0.02, 0.06, 0.52],  # on the target
            [0.0, 0.0, 1.4],  # the wall: too deep
            [np.nan, np.nan, np.nan],  # no stereo partner
            [-0.3, 0.05, 0.6],  # in the workspace but far from the goal
            [0.21, 0.04, 0.47],  # on the arm at rest
            [0.11, 0.06, 0.47],  # at the waypoint
        ]
    )
    roles = assign_roles(points, goal_3d=goal, waypoints_3d=waypoint, arm_3d=arm)
    B, T, W = Role.BACKGROUND, Role.TARGET, Role.WAYPOINT
    assert roles.tolist() == [T, B, B, B, B, W]
    task_roles = assign_roles(points, arm_3d=arm)  # a task scene: no goal known
    assert task_roles.tolist() == [T, B, B, T, B, T]
