"""A stereo calibration in millimetres is not taken silently for metres.

``camera_calibration`` and Kalibr take the target's square size in metres; given millimetres,
the right camera's ``P[0,3] = -fx * baseline`` is 1000x too large, and every 3-D path, APD and
MSD with it, while everything in pixels stays right. A baseline beyond 5 m now draws a warning
in ingest and info. The log is the sample demonstration (its first 30 frames, ``short``) as a
ZED writes it (mcap's writer), with the right CameraInfo's ``P[0,3]`` in millimetres.
"""

from __future__ import annotations

import copy

import numpy as np

from tests.commands import tpi
from tests.foreign import CAMERA_INFO, SAMPLES, ZED, Record, rig_records, write_log
from tests.ingest.conftest import Short

WARNING = (
    "baseline 68 m: a stereo camera's is centimetres, so the calibration is likely in millimetres"
)


def test_a_baseline_in_millimetres_is_warned_about(short: Short, tmp_path):
    demo = short.source
    records = []
    for r in rig_records(demo, ZED):
        if r.msgtype == CAMERA_INFO and "/right/" in r.topic:
            msg = copy.copy(r.msg)
            msg.p = np.array(msg.p, np.float64)
            msg.p[3] *= 1000  # -fx * 0.068 m became -fx * 68 "m"
            r = Record(r.topic, r.msgtype, r.log_ns, msg)
        records.append(r)
    log = write_log(tmp_path / "mm.mcap", records, "mcap", demo.store)
    store = tmp_path / "s.sqlite"
    ran = tpi("ingest", log, "--store", store, "-v")
    assert ran.returncode == 0, ran.stdout
    assert WARNING in " ".join(ran.stdout.split())
    ran = tpi("plan", "--task", log, "--store", store, "--out", tmp_path / "plan.mcap")
    assert ran.returncode == 0, ran.stderr
    assert WARNING in " ".join(ran.stdout.split())  # the task's calibration is said too


def test_a_metre_baseline_gives_no_such_warning():
    ran = tpi("info", SAMPLES / "exp1_subj01.mcap")
    assert ran.returncode == 0, ran.stderr
    assert "baseline" not in ran.stdout
