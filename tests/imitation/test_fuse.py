"""Template fusion: common time base, weighted mean, fused plans closer to the truth."""

from __future__ import annotations

import numpy as np
import pytest

from tpi_logs.errors import TpiError
from tpi_logs.imitation.fuse import fuse_paths, normalised_weights, resample


def _truth(steps: int) -> np.ndarray:
    """A curved reach in pixels, sampled at ``steps`` equal times."""
    t = np.linspace(0, 1, steps)[:, None]
    return np.hstack([60 + 180 * t, 200 - 120 * t - 60 * np.sin(np.pi * t)])


def _msd(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean(np.sum((a - b) ** 2, axis=-1)))


def test_resample_keeps_ends_and_reproduces_a_smooth_path():
    fine = _truth(200)
    coarse = resample(_truth(30), 200)
    np.testing.assert_allclose(coarse[[0, -1]], fine[[0, -1]])
    assert np.abs(coarse - fine).max() < 0.05
    np.testing.assert_array_equal(resample(fine, 200), fine)
    assert resample(fine[:1], 5).shape == (5, 2)


def test_fusing_copies_returns_the_path():
    path = _truth(47)
    np.testing.assert_allclose(fuse_paths([path, path, path], [0.2, 0.5, 0.3]), path)


def test_weights_pull_towards_their_template():
    shift = np.array([10.0, 0.0])
    a, b = _truth(40), _truth(40) + shift
    np.testing.assert_allclose(fuse_paths([a, b], [3, 1]), a + shift / 4)


def test_fused_noisy_demonstrations_are_closer_to_the_truth_than_each_one():
    rng = np.random.default_rng(21)
    truth = _truth(60)
    demos = []
    for _ in range(6):
        steps = int(rng.integers(45, 80))
        t = np.linspace(0, 1, steps)[:, None]
        wobble = rng.normal(0, 6, (1, 2)) * np.sin(np.pi * t) + rng.normal(0, 2, (1, 2)) * np.sin(
            2 * np.pi * t
        )
        demos.append(resample(truth, steps) + wobble)
    fused = fuse_paths(demos)
    single = [_msd(resample(d, len(truth)), truth) for d in demos]
    fused_msd = _msd(resample(fused, len(truth)), truth)
    assert fused_msd < 0.5 * np.mean(single)
    assert abs(len(fused) - np.mean([len(d) for d in demos])) <= 0.5


@pytest.mark.parametrize(
    ("weights", "message"),
    [([1, 2], "2 weights given for 3 templates"), ([1, -1, 1], ">= 0"), ([0, 0, 0], "not all 0")],
)
def test_bad_weights_are_clear_errors(weights, message):
    with pytest.raises(TpiError, match=message):
        normalised_weights(weights, 3)
    with pytest.raises(TpiError, match="at least one template"):
        normalised_weights(None, 0)
