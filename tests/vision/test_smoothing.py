import numpy as np

from tpi_logs.vision.smoothing import smooth_path


def _reach(rng, p):
    """A minimum-jerk reach with a lateral bulge, in pixels: (p, 2)."""
    tau = np.linspace(0.0, 1.0, p)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    a, b = rng.uniform(40, 280, 2), rng.uniform(40, 200, 2)
    return a + s[:, None] * (b - a) + 15 * np.sin(np.pi * tau)[:, None] * np.array([1.0, -1.0])


def test_removes_quantisation_noise_within_half_a_pixel():
    rng = np.random.default_rng(0)
    for _ in range(10):
        truth = np.stack([_reach(rng, 60) for _ in range(4)], axis=1)  # (p, m, 2)
        offset = rng.uniform(-0.5, 0.5, truth.shape[1:])
        readings = np.round(truth + offset) - offset  # pixel quantisation
        smoothed = smooth_path(readings)
        assert smoothed.shape == readings.shape
        assert np.abs(smoothed - readings).max() <= 0.5 + 1e-9  # never bent beyond 0.5 px
        error = np.sqrt(np.mean((smoothed - truth) ** 2))
        assert error < 0.85 * np.sqrt(np.mean((readings - truth) ** 2))


def test_nan_runs_are_kept_and_smoothed_apart():
    rng = np.random.default_rng(1)
    path = np.round(_reach(rng, 50))
    path[20:25] = np.nan
    smoothed = smooth_path(path)
    assert np.isnan(smoothed[20:25]).all()
    assert np.isfinite(smoothed[:20]).all() and np.isfinite(smoothed[25:]).all()


def test_straight_line_is_kept():
    t = np.arange(40.0)
    line = np.column_stack([3.0 * t + 1.0, -0.5 * t + 7.0])
    assert np.allclose(smooth_path(line), line)


def test_batched_runs_equal_each_run_smoothed_alone():
    """Columns and NaN-separated runs of one length are smoothed together; each must come out
    as if it were smoothed on its own (same ridge, same fit)."""
    rng = np.random.default_rng(2)
    path = np.stack([_reach(rng, 70) for _ in range(9)], axis=1)  # (p, m, 2)
    path = np.round(path + rng.normal(0, 0.2, path.shape))
    path[30:33, 1] = path[:25, 2] = path[10, 3, 0] = path[60:, 4] = np.nan  # runs of many lengths
    path[:, 5] = path[:, 6] + 40.0  # identical shapes: equal ridges, batched side by side
    for tolerance in (0.5, 1.0):
        batched = smooth_path(path, smoothing_px=tolerance)
        assert np.array_equal(np.isnan(batched), np.isnan(path))
        for j in range(path.shape[1]):
            ok = np.isfinite(path[:, j]).all(axis=1)
            edges = np.flatnonzero(np.diff(np.concatenate([[0], ok, [0]])))
            for start, stop in zip(edges[::2], edges[1::2], strict=True):
                alone = smooth_path(path[start:stop, j], smoothing_px=tolerance)
                np.testing.assert_allclose(batched[start:stop, j], alone, rtol=0, atol=1e-9)
        assert np.abs(batched - path)[np.isfinite(path)].max() <= tolerance + 1e-9
        assert not np.allclose(batched, path, equal_nan=True)  # it did smooth
