"""The looker threads change when a frame's work runs, never what the pass collects."""

import numpy as np
import pytest

from tpi_logs.ingest import stream
from tpi_logs.ingest.build import read_log


@pytest.mark.parametrize("key", ["exp5", "exp5_raw", "ros1"])
def test_threads_or_none_collect_the_same_observations(logs, monkeypatch, key):
    monkeypatch.setattr(stream, "LOOKERS", 0)
    alone = read_log(logs[key]).observations
    monkeypatch.setattr(stream, "LOOKERS", 2)
    monkeypatch.setattr(stream, "_AHEAD", 2)  # the queue fills and drains many times
    threaded = read_log(logs[key]).observations
    assert threaded.content_hash == alone.content_hash
    assert np.array_equal(threaded.stamps, alone.stamps)
    for cam in alone.markers:
        assert np.array_equal(threaded.markers[cam], alone.markers[cam], equal_nan=True)
        assert np.array_equal(threaded.rest_images[cam], alone.rest_images[cam])
    assert (threaded.t_start, threaded.t_end) == (alone.t_start, alone.t_end)
    assert threaded.rest_frames == alone.rest_frames > 0
