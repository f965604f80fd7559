"""APD, MSD, R² (paper eqs 12-14) and the cubic-spline resampling, against known answers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tpi_logs.errors import TpiError
from tpi_logs.metrics import equal_length_metrics, path_metrics
from tpi_logs.resample import resample

SETTINGS = settings(max_examples=30, deadline=None)


def curve(seed: int, p: int, d: int = 2) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, p)[:, None]
    return (
        rng.uniform(0, 100, d) + t * rng.uniform(50, 150, d) + np.sin(3 * t) * rng.normal(0, 20, d)
    )


@SETTINGS
@given(seed=st.integers(0, 10**6), p=st.integers(4, 120), basis=st.sampled_from(["time", "arc"]))
def test_a_path_against_itself_is_perfect(seed: int, p: int, basis: str) -> None:
    path = curve(seed, p)
    m = path_metrics(path, path, basis=basis)
    assert m.apd == 0.0 and m.msd == 0.0 and m.r2 == pytest.approx(1.0, abs=1e-12)


def test_known_values_on_straight_lines() -> None:
    t = np.linspace(0.0, 1.0, 11)[:, None]
    line = t * np.array([30.0, 40.0])  # length 50
    shifted = line + np.array([3.0, 4.0])
    assert path_metrics(shifted, line).msd == pytest.approx(25.0)
    assert path_metrics(shifted, line).apd == pytest.approx(0.0, abs=1e-12)
    assert path_metrics(shifted, line).r2 == pytest.approx(1.0)
    assert path_metrics(2 * line, line).apd == pytest.approx(50.0)
    assert path_metrics(line[::-1], line).r2 == pytest.approx(-1.0)


def test_the_shorter_path_is_lengthened_on_a_cubic_spline() -> None:
    t_long = np.linspace(0.0, 1.0, 41)
    t_short = np.linspace(0.0, 1.0, 13)
    cubic = lambda t: np.stack([t**3 - t, 2 * t**2 + 1], axis=1)  # noqa: E731
    np.testing.assert_allclose(resample(cubic(t_short), 41), cubic(t_long), atol=1e-12)
    m = path_metrics(cubic(t_short) * 100, cubic(t_long) * 100)
    assert m.msd < 1e-20 and m.r2 == pytest.approx(1.0)


def test_arclength_resampling_spaces_points_evenly_whatever_the_speed() -> None:
    s = np.linspace(0.0, 1.0, 30) ** 3  # slow start, fast end
    line = np.outer(s, [60.0, 80.0])
    even = resample(line, 30, basis="arc")
    np.testing.assert_allclose(np.linalg.norm(np.diff(even, axis=0), axis=1), 100.0 / 29, rtol=1e-6)
    uniform = np.outer(np.linspace(0.0, 1.0, 30), [60.0, 80.0])
    assert path_metrics(line, uniform, basis="arc").msd < 1e-9
    assert path_metrics(line, uniform, basis="time").msd > 10.0


def test_markers_are_stacked() -> None:
    a = np.stack([curve(1, 40), curve(2, 40)], axis=1)  # (p, 2 markers, 2)
    b = a + np.array([1.0, 0.0])
    m = path_metrics(a, b)
    assert m.msd == pytest.approx(2.0)  # both markers off by 1 px


def test_vectorised_metrics_equal_one_by_one() -> None:
    a = np.stack([curve(s, 50) for s in range(6)])
    b = np.stack([curve(s + 10, 50) for s in range(6)])
    batch = equal_length_metrics(a, b)
    for i in range(6):
        one = equal_length_metrics(a[i], b[i])
        assert batch.apd[i] == pytest.approx(one.apd)
        assert batch.msd[i] == pytest.approx(one.msd)
        assert batch.r2[i] == pytest.approx(one.r2)


def test_a_path_that_does_not_move_has_no_correlation() -> None:
    still = np.ones((10, 2))
    assert np.isnan(path_metrics(still, curve(0, 10)).r2)


def test_bad_inputs_are_clear_errors() -> None:
    with pytest.raises(TpiError, match="basis must be"):
        path_metrics(curve(0, 5), curve(0, 5), basis="speed")
    with pytest.raises(TpiError, match="not comparable"):
        path_metrics(curve(0, 5, d=2), curve(0, 5, d=3))
    with pytest.raises(TpiError, match="NaN"):
        resample(np.full((4, 2), np.nan), 8)
