"""Stereo pairing by header stamp: every pair within tolerance, nothing lost or invented."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tpi_logs.ingest.pairing import StampPairer

MS = 1_000_000


def run(left: list[int], right: list[int], order: list[bool], tol: int = 5 * MS):
    pairer: StampPairer[int] = StampPairer(tolerance=tol)
    pairs = []
    li = ri = 0
    for take_left in order:
        if take_left and li < len(left):
            pairs += pairer.push("left", left[li], li)
            li += 1
        elif ri < len(right):
            pairs += pairer.push("right", right[ri], ri)
            ri += 1
    while li < len(left):
        pairs += pairer.push("left", left[li], li)
        li += 1
    while ri < len(right):
        pairs += pairer.push("right", right[ri], ri)
        ri += 1
    pairs += pairer.finish()
    return pairs, pairer.unpaired


def test_jittered_streams_pair_frame_by_frame_and_report_dropped_frames() -> None:
    left = [i * 50 * MS for i in range(20)]
    right = [t + (i % 3 - 1) * MS for i, t in enumerate(left)]
    del right[7]  # a dropped right frame
    pairs, unpaired = run(left, right, [True, False] * 40)
    assert len(pairs) == 19
    assert unpaired == {"left": 1, "right": 0}
    assert all(abs(left[li] - right[ri]) <= 5 * MS for _, li, ri in pairs)
    assert 7 not in [li for _, li, _ in pairs]


@settings(suppress_health_check=[HealthCheck.too_slow], deadline=None)  # the box is shared
@given(
    st.lists(st.integers(20, 80), min_size=1, max_size=40),
    st.lists(st.integers(-8, 8), min_size=40, max_size=40),
    st.lists(st.booleans(), max_size=100),
    st.sets(st.integers(0, 39), max_size=10),
)
def test_pairs_are_within_tolerance_ordered_and_account_for_every_frame(
    gaps: list[int], jitter: list[int], order: list[bool], dropped: set[int]
) -> None:
    left = [sum(gaps[: i + 1]) * MS for i in range(len(gaps))]
    right = [t + jitter[i] * MS for i, t in enumerate(left) if i not in dropped]
    pairs, unpaired = run(left, right, order)
    assert all(abs(left[li] - right[ri]) <= 5 * MS for _, li, ri in pairs)
    lefts = [li for _, li, _ in pairs]
    rights = [ri for _, _, ri in pairs]
    assert lefts == sorted(set(lefts)) and rights == sorted(set(rights))
    assert len(pairs) + unpaired["left"] == len(left)
    assert len(pairs) + unpaired["right"] == len(right)
    # frames with a partner within 2 ms can never be confused with a neighbour 20 ms away
    for i in range(len(left)):
        if i not in dropped and abs(jitter[i]) <= 2:
            assert i in lefts


def test_a_silent_camera_keeps_only_max_pending_frames() -> None:
    pairer: StampPairer[int] = StampPairer(max_pending=4)
    for i in range(10):
        assert pairer.push("left", i * 50 * MS, i) == []
    assert pairer.unpaired["left"] == 6
    pairer.finish()
    assert pairer.unpaired == {"left": 10, "right": 0}
