"""A Kalibr camchain whose cam0 is the right camera: the pair is read the right way round.

Kalibr numbers cameras in the order of the topics it was given; it has no left and right. With
cam0 the right camera, ``T_cn_cnm1`` holds a positive x translation and the pair was refused
as "wrong-signed baseline ... left and right are swapped", which the user cannot fix: the
camchain, not a flag, says which calibration is cam0. The log is the sample demonstration (its
first 30 frames, ``short``) with its right frames on /cam0 and its left ones on /cam1 (mcap's
writer), the camchain says so.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.foreign import STEREO, Rig, Stream, build, calibrations, kalibr_camchain, rig_records
from tests.ingest.conftest import Short, deviation
from tests.ingest.test_calibration_files import side
from tpi_logs.ingest.build import read_log, template_of
from tpi_logs.ingest.calibration import load_calibration
from tpi_logs.ingest.config import config_from_options

SWAPPED = Rig(
    images={
        "left": (Stream("/cam1/image_raw", "rgb8"),),
        "right": (Stream("/cam0/image_raw", "rgb8"),),
    },
    infos={"left": None, "right": None},
    frame_ids={"left": "cam1", "right": "cam0"},
)


def test_a_camchain_with_cam0_on_the_right_gives_the_sample_template(short: Short, tmp_path):
    demo, original = short.source, short.template
    cals = calibrations(rig_records(demo, STEREO))
    chain = tmp_path / "camchain.yaml"  # cam0 = the right camera; cam1 sits 0.068 m to its left
    chain.write_text(
        kalibr_camchain(cals["right"], cals["left"], ["/cam0/image_raw", "/cam1/image_raw"], -0.068)
    )
    log = build(tmp_path / "kalibr.mcap", demo, SWAPPED)
    config = config_from_options(None, None, None, "auto", calibration=[chain])
    template = template_of(read_log(log, config))[0]
    assert template.scene.calibration.baseline == pytest.approx(0.068)
    assert template.scene.calibration.left.frame_id == "cam1"
    assert deviation(template, original) <= 0.01
    assert np.nanmax(np.linalg.norm(template.path_3d - original.path_3d, axis=-1)) < 1e-6


def test_a_camchain_with_cam1_on_the_left_names_its_topics_so(tmp_path):
    """The unit view of the same: cam1's topic and calibration become the left camera's."""
    chain = tmp_path / "c.yaml"
    chain.write_text(kalibr_camchain(side(), side(), ["/a", "/b"], -0.1))
    files = load_calibration([chain])
    assert files.topics == {"left": "/b", "right": "/a"}
    assert files.stereo.baseline == pytest.approx(0.1)
