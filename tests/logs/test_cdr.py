"""CdrBuilder writes exactly the bytes rosbags' serialize_cdr writes for the same message."""

from __future__ import annotations

import numpy as np
import pytest

from tpi_logs.logs.cdr import CdrBuilder, float64_bytes
from tpi_logs.logs.schemas import typestore

T = typestore().types


def _time(stamp: int) -> object:
    sec, nanosec = divmod(stamp, 10**9)
    return T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def _color(rgba: tuple[float, ...]) -> object:
    return T["foxglove_msgs/msg/Color"](*rgba)


def _annotations(rng: np.random.Generator, n_points: list[int], text: str) -> tuple[object, bytes]:
    """One ImageAnnotations built both ways: typestore objects, and CdrBuilder from arrays."""
    stamp = int(rng.integers(0, 2**40))
    rgba = tuple(rng.random(4))
    clouds = [rng.normal(size=(n, 2)) * 100 for n in n_points]
    point2 = T["foxglove_msgs/msg/Point2"]
    shapes = [
        T["foxglove_msgs/msg/PointsAnnotation"](
            timestamp=_time(stamp), type=k % 5, points=[point2(x=x, y=y) for x, y in xy],
            outline_color=_color(rgba), outline_colors=[], fill_color=_color((0, 0, 0, 0)),
            thickness=1.5,
        )
        for k, xy in enumerate(clouds)
    ]  # fmt: skip
    circle = T["foxglove_msgs/msg/CircleAnnotation"](
        timestamp=_time(stamp), position=point2(x=1.25, y=-3.5), diameter=6.0, thickness=1.5,
        fill_color=_color((0, 0, 0, 0)), outline_color=_color(rgba),
    )  # fmt: skip
    label = T["foxglove_msgs/msg/TextAnnotation"](
        timestamp=_time(stamp), position=point2(x=4.0, y=12.0), text=text, font_size=10.0,
        text_color=_color((1, 1, 1, 1)), background_color=_color((0, 0, 0, 0.5)),
    )  # fmt: skip
    message = T["foxglove_msgs/msg/ImageAnnotations"](
        circles=[circle], points=shapes, labels=[label]
    )
    out = CdrBuilder().count(1)
    out.time(stamp).float64s(float64_bytes(1.25, -3.5)).float64(6.0).float64(1.5)
    out.float64s(float64_bytes(0, 0, 0, 0)).float64s(float64_bytes(*rgba))
    out.count(len(clouds))
    for k, xy in enumerate(clouds):
        out.time(stamp).uint8(k % 5).structs(xy).float64s(float64_bytes(*rgba)).count(0)
        out.float64s(float64_bytes(0, 0, 0, 0)).float64(1.5)
    out.count(1).time(stamp).float64s(float64_bytes(4.0, 12.0)).string(text)
    out.float64(10.0).float64s(float64_bytes(1, 1, 1, 1)).float64s(float64_bytes(0, 0, 0, 0.5))
    return message, out.data()


@pytest.mark.parametrize(
    ("n_points", "text"),
    [([3, 0, 5], "plan abc step 7"), ([0], ""), ([1, 2, 3, 4], "ünïcode step 12345"), ([], "x")],
)
def test_image_annotations_match_rosbags_bytes(n_points: list[int], text: str) -> None:
    rng = np.random.default_rng(len(text) + sum(n_points))
    message, data = _annotations(rng, n_points, text)
    expected = bytes(typestore().serialize_cdr(message, "foxglove_msgs/msg/ImageAnnotations"))
    assert data == expected
    decoded = typestore().deserialize_cdr(data, "foxglove_msgs/msg/ImageAnnotations")
    assert [len(p.points) for p in decoded.points] == n_points
    assert decoded.labels[0].text == text


def test_tracked_markers_match_rosbags_bytes() -> None:
    """Strings, a Point sequence and a bool sequence after a Header (odd alignments)."""
    rng = np.random.default_rng(3)
    names, xyz, seen = ["a", "elbow", "hand"], rng.normal(size=(3, 3)), np.array([1, 0, 1], bool)
    point = T["geometry_msgs/msg/Point"]
    header = T["std_msgs/msg/Header"](stamp=_time(123_456_789_012), frame_id="left_optical")
    message = T["tpi_msgs/msg/TrackedMarkers"](
        header=header, names=names, positions=[point(x=x, y=y, z=z) for x, y, z in xyz],
        visible=seen, rectified=True,
    )  # fmt: skip
    out = CdrBuilder().time(123_456_789_012).string("left_optical").strings(names)
    data = out.structs(xyz).bools(seen).uint8(1).data()
    assert data == bytes(typestore().serialize_cdr(message, "tpi_msgs/msg/TrackedMarkers"))


def test_a_wrong_order_of_fields_gives_other_bytes() -> None:
    """The builder is only as right as its caller's field order: a swap is not hidden."""
    rng = np.random.default_rng(0)
    message, data = _annotations(rng, [2], "t")
    expected = bytes(typestore().serialize_cdr(message, "foxglove_msgs/msg/ImageAnnotations"))
    swapped = bytearray(data)
    swapped[-8:], swapped[-16:-8] = data[-16:-8], data[-8:]
    assert bytes(swapped) != expected
