"""The world's geometry and kinematics: determinism, timing, and paths that follow the scene."""

from __future__ import annotations

import numpy as np
import pytest

from tpi_logs.errors import TpiError
from tpi_logs.sample import world
from tpi_logs.sample.world import EXPERIMENTS, SUBJECTS, make_demonstration, project, to_table

ALL = [(e, s) for e in EXPERIMENTS for s in range(1, SUBJECTS + 1)]


@pytest.fixture(scope="module")
def demos() -> dict[tuple[int, int], world.Demonstration]:
    return {key: make_demonstration(*key) for key in ALL}


def test_same_seed_same_world_and_other_seed_another(demos) -> None:
    again = make_demonstration(3, 4)
    assert np.array_equal(again.markers, demos[3, 4].markers)
    assert np.array_equal(again.stamps_right, demos[3, 4].stamps_right)
    other = make_demonstration(3, 4, seed=1).markers
    assert other.shape != again.markers.shape or not np.allclose(other, again.markers)


def test_durations_rate_and_stereo_stamps(demos) -> None:
    for demo in demos.values():
        seconds = (demo.stamps[-1] - demo.stamps[0]) * 1e-9
        assert 2.0 <= seconds <= 4.0
        assert np.all(np.diff(demo.stamps) == world.FRAME_NS)
        assert np.all(np.abs(demo.stamps_right - demo.stamps) <= 1_000_000)
        assert demo.markers.shape == (demo.frames, 4, 3)


def test_fifteen_distinct_subjects(demos) -> None:
    durations = {demos[1, s].frames for s in range(1, SUBJECTS + 1)}
    ends = np.array([demos[1, s].markers[-1, 3] for s in range(1, SUBJECTS + 1)])
    assert len(durations) >= 8
    assert np.min(np.linalg.norm(ends[:, None] - ends[None], axis=-1) + np.eye(SUBJECTS)) > 1e-3


def test_rest_then_motion_then_hold_at_the_grasp(demos) -> None:
    for demo in demos.values():
        rest = demo.markers[: demo.rest_frames]
        assert np.array_equal(rest, np.repeat(rest[:1], len(rest), axis=0))
        assert np.linalg.norm(demo.markers[-1, 3] - demo.grasp) < 1e-9
        travelled = np.linalg.norm(demo.markers[-1, 3] - demo.markers[0, 3])
        assert travelled > 0.15


def test_arm_segments_keep_their_lengths(demos) -> None:
    for demo in demos.values():
        lengths = np.linalg.norm(np.diff(demo.markers, axis=1), axis=-1)  # (p, 3)
        assert np.ptp(lengths, axis=0).max() < 1e-6


def test_forearm_approaches_orthogonal_to_the_strip(demos) -> None:
    for demo in demos.values():
        strip = demo.scene.strip
        normal = -np.array([np.cos(strip.yaw), np.sin(strip.yaw)])  # approach direction
        forearm = to_table(demo.markers[-1, 3]) - to_table(demo.markers[-1, 2])
        cos = forearm[:2] @ normal / np.linalg.norm(forearm[:2])
        assert np.degrees(np.arccos(cos)) < 8.0


def test_paths_follow_the_scene(demos) -> None:
    for s in range(1, SUBJECTS + 1):
        climb = to_table(demos[3, s].markers[:, 3])[:, 2]
        flat = to_table(demos[1, s].markers[:, 3])[:, 2]
        assert climb[-1] - climb[0] > 0.09 and flat[-1] - flat[0] < 0.07
        five = demos[5, s]
        assert five.waypoint.shape == (1, 3) and demos[1, s].waypoint.shape == (0, 3)
        miss = np.min(np.linalg.norm(five.markers[:, 3] - five.waypoint[0], axis=1))
        assert miss < 0.01
    turned = {e: demos[e, 1].scene.target.yaw for e in EXPERIMENTS}
    assert turned[1] == 0.0 and turned[2] != 0.0 and turned[4] != 0.0


def test_markers_in_view_of_both_cameras(demos) -> None:
    for demo in demos.values():
        for camera in ("left", "right"):
            px = project(demo.markers, camera)
            assert np.all((px > 2) & (px < [world.WIDTH - 3, world.HEIGHT - 3]))
        assert np.all(demo.markers[..., 2] > 0.2)


def test_task_is_the_scene_at_rest(demos) -> None:
    demo = demos[2, 5]
    task = demo.task()
    assert task.kind == "task" and task.frames == 20
    assert np.array_equal(task.markers, np.repeat(demo.markers[:1], 20, axis=0))
    assert np.array_equal(task.stamps, demo.stamps[:20])
    assert np.array_equal(task.stamps_right, demo.stamps_right[:20])
    assert task.scene == demo.scene


def test_bad_experiment_or_subject() -> None:
    with pytest.raises(TpiError, match="experiment 6"):
        make_demonstration(6, 1)
    with pytest.raises(TpiError, match="subject 0"):
        make_demonstration(1, 0)
