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


def _bisected(values, tolerance, t_key):
    """The ridge bisection done plainly (the oracle of ``_smooth_runs``): every run's fit
    evaluated at every one of its 40 midpoints, with the same products (``_times``)."""
    from tpi_logs.vision.smoothing import _basis, _times

    n, b, d = values.shape
    eigenvalues, eigenvectors, trend_projector = _basis(t_key)
    flat = values.reshape(n, b * d)
    trend = _times(trend_projector, flat)
    coeffs = _times(eigenvectors.T, flat - trend).reshape(n, b, d)
    scale = eigenvalues.max()

    def fit(log_lam):
        shrink = eigenvalues[:, None] / (eigenvalues[:, None] + 10.0**log_lam * scale)
        return trend + _times(eigenvectors, (shrink[:, :, None] * coeffs).reshape(n, b * d))

    def too_far(fitted):
        return np.abs(fitted - flat).max(axis=0).reshape(b, d).max(axis=1) > tolerance

    lo, hi = np.full(b, -12.0), np.full(b, 12.0)
    smoothest = ~too_far(fit(hi))
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        bad = too_far(fit(mid))
        hi, lo = np.where(bad, mid, hi), np.where(bad, lo, mid)
    return fit(np.where(smoothest, 12.0, lo)).reshape(n, b, d)


def test_located_bisection_is_the_plain_bisection():
    """``_smooth_runs`` decides most bisection steps from Newton-located crossings; its fits
    must be the plain bisection's bit for bit, also for runs within the tolerance at the
    strongest ridge (a line, a huge tolerance) or beyond it at the weakest (a tiny one)."""
    from tpi_logs.vision.smoothing import _smooth_runs

    rng = np.random.default_rng(3)
    for p in (5, 23, 62, 97):
        t_key = tuple(np.round(np.arange(p) / 3.0, 9).tolist())
        runs = np.stack([_reach(rng, p) for _ in range(40)], axis=1)
        runs = np.round(runs + rng.normal(0, rng.uniform(0.1, 4.0, 40)[None, :, None], runs.shape))
        line = np.linspace(0, 1, p)[:, None] * np.array([30.0, -7.0]) + 5.0
        runs[:, 0], runs[:, 1] = line, line + rng.normal(0, 1e-3, (p, 2))
        for tolerance in (1e-9, 0.25, 0.5, 2.0, 1e4):
            ours = _smooth_runs(runs, tolerance, t_key)
            assert np.array_equal(ours, _bisected(runs, tolerance, t_key)), (p, tolerance)
