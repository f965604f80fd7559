"""The batched metrics (``resample_many``, ``path_metrics_many``) equal the one-pair functions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tpi_logs.errors import TpiError
from tpi_logs.metrics import (
    human_at,
    keyed_metrics,
    metric_key,
    path_metrics,
    path_metrics_many,
)
from tpi_logs.resample import resample, resample_many

BASES = st.sampled_from(["time", "arc"])


def paths(seed: int, count: int, shape: tuple[int, ...] = (2,)) -> list[np.ndarray]:
    """Random walks of 2..80 points; some on a 1 px lattice (repeated points, as routes are),
    some with a pause, one that never moves."""
    rng = np.random.default_rng(seed)
    out = []
    for n in range(count):
        walk = np.cumsum(rng.normal(0, 3, (int(rng.integers(2, 80)), *shape)), axis=0)
        if n % 3 == 0:
            walk = np.round(walk)
        if n % 5 == 1 and len(walk) > 8:
            walk[3:7] = walk[3]
        out.append(walk)
    out.append(np.repeat(out[0][:1], 5, axis=0))
    return out


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10**6), by=BASES, markers=st.booleans())
def test_resample_many_is_the_loop_bit_for_bit(seed: int, by: str, markers: bool) -> None:
    batch = paths(seed, 40, (4, 3) if markers else (2,))
    sizes = [int(n) for n in np.random.default_rng(seed).integers(2, 100, len(batch))]
    many = resample_many(batch, sizes, basis=by)
    for path, n, got in zip(batch, sizes, many, strict=True):
        assert got.shape == (n, *path.shape[1:])
        np.testing.assert_array_equal(got, resample(path, n, basis=by))


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10**6), by=BASES)
def test_path_metrics_many_is_the_loop(seed: int, by: str) -> None:
    plans = paths(seed, 30, (3,))
    humans = paths(seed + 1, 30, (3,))
    humans[-10:] = [humans[0]] * 10  # one human path shared by plans of different lengths
    many = path_metrics_many(plans, humans, basis=by)
    for n, (plan, human) in enumerate(zip(plans, humans, strict=True)):
        one = path_metrics(plan, human, basis=by)
        for field in ("apd", "msd", "r2"):
            np.testing.assert_array_equal(getattr(many, field)[n], getattr(one, field))


def test_bad_input_is_named() -> None:
    good = paths(1, 2)
    with pytest.raises(TpiError, match="NaN"):
        resample_many([good[0], np.full((4, 2), np.nan)], [10, 10])
    with pytest.raises(TpiError, match="share"):
        resample_many([good[0], np.zeros((4, 3))], [10, 10])
    with pytest.raises(TpiError, match="not comparable"):
        path_metrics_many([good[0]], [np.zeros((4, 3))])
    assert resample_many([], []) == []


def test_keyed_metrics_are_path_metrics_of_each_pair_under_their_keys() -> None:
    plans, humans = paths(3, 9), paths(4, 9)
    keyed = keyed_metrics("3d", plans, humans)
    assert sorted(keyed) == sorted(
        f"{m}_{b}_3d" for m in ("apd", "msd", "r2") for b in ("time", "arc")
    )
    for n, (plan, human) in enumerate(zip(plans, humans, strict=True)):
        for basis in ("time", "arc"):
            one = path_metrics(plan, human, basis=basis)
            for metric in ("apd", "msd", "r2"):
                got, want = keyed[metric_key(metric, basis, "3d")][n], getattr(one, metric)
                assert got == pytest.approx(want, rel=1e-9, abs=1e-9, nan_ok=True)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10**6))
def test_humans_resampled_once_give_the_metrics_of_resampling_them_with_each_plan(seed: int):
    """The study keeps each human path as resampled for a plan length and reuses it for every
    later plan of that length (``human_at``, ``humans_resampled``): the same bits."""
    plans, humans = paths(seed, 30), paths(seed + 1, 30)
    plans = plans[: len(humans)]
    for basis in ("time", "arc"):
        want = path_metrics_many(plans, humans, basis=basis)
        kept = human_at(humans, [len(p) for p in plans], basis=basis)
        got = path_metrics_many(plans, kept, basis=basis, humans_resampled=True)
        for metric in ("apd", "msd", "r2"):
            np.testing.assert_array_equal(getattr(got, metric), getattr(want, metric))
    resampled = {b: human_at(humans, [len(p) for p in plans], basis=b) for b in ("time", "arc")}
    want_all = keyed_metrics("left", plans, humans)
    got_all = keyed_metrics("left", plans, humans, resampled=resampled)
    assert want_all.keys() == got_all.keys()
    for key in want_all:
        np.testing.assert_array_equal(got_all[key], want_all[key])
