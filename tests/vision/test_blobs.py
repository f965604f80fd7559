"""The compiled marker kernel against OpenCV: class pixels, the component it picks, the sorts."""

import cv2
import numpy as np
import pytest

from tpi_logs.template import MARKER_RGB, MARKERS
from tpi_logs.vision import blobs, blobs_numpy
from tpi_logs.vision.markers import DEFAULT_MARKER_CLASSES, ColourClass, _tables, detect_markers


def test_class_bits_equal_opencv_masks_for_every_colour():
    """One table pass gives each class exactly its ``cv2.inRange`` mask, for all 2^24 colours."""
    classes = (*DEFAULT_MARKER_CLASSES, ColourClass("grey", (40, 200), (118, 138), (118, 138)))
    assert len(classes) <= 8  # the masks' bits are compared as one uint8 per colour
    luts, _ = _tables(classes)
    level = np.arange(256, dtype=np.uint8)
    for red in np.split(level, 8):  # every colour, red-major: 1024 x 2048 frames
        rgb = np.empty((len(red), 256, 256, 3), np.uint8)
        rgb[..., 0], rgb[..., 1], rgb[..., 2] = red[:, None, None], level[:, None], level
        rgb = rgb.reshape(1024, -1, 3)
        rgb.flags.writeable = False  # as detect_markers passes frames: one compiled specialisation
        bits = blobs.class_bits(rgb, luts)
        assert bits.max() < 2 ** len(classes)  # no bit beyond the classes'
        yuv = cv2.cvtColor(rgb, cv2.COLOR_RGB2YUV)
        want = np.zeros(bits.shape, np.uint8)
        for k, cls in enumerate(classes):
            want |= cls.mask(yuv) & np.uint8(1 << k)  # 255 inside the box: bit k
        wrong = np.bitwise_or.reduce(bits.astype(np.uint8) ^ want, axis=None)
        assert not wrong, [cls.name for k, cls in enumerate(classes) if wrong >> k & 1]


_SHAPES = [  # four pixels each: squares, lines, L and S shapes, diagonals (8-connected)
    [(0, 0), (0, 1), (1, 0), (1, 1)],
    [(0, 0), (0, 1), (0, 2), (0, 3)],
    [(0, 0), (1, 0), (2, 0), (3, 0)],
    [(0, 0), (1, 0), (2, 0), (2, 1)],
    [(0, 1), (1, 1), (1, 0), (2, 0)],
    [(0, 0), (1, 1), (2, 2), (3, 3)],
]


@pytest.mark.parametrize("seed", range(8))
def test_picks_the_component_opencv_labels_first_among_the_largest(seed):
    """Blobs of one marker colour, the largest a many-way tie at odd and even rows and columns:
    the marker found is the largest component of ``connectedComponentsWithStats`` that it
    numbers first."""
    rng = np.random.default_rng(seed)
    image = np.full((240, 320, 3), 128, np.uint8)
    cells = [(y, x) for y in range(8, 224, 9) for x in range(8, 304, 9)]
    for i in rng.permutation(len(cells))[:60]:
        y, x = cells[i][0] + rng.integers(0, 3), cells[i][1] + rng.integers(0, 3)
        shape = _SHAPES[rng.integers(len(_SHAPES))] if rng.random() < 0.3 else [(0, 0), (0, 1)]
        for dy, dx in shape:
            image[y + dy, x + dx] = MARKER_RGB["hand"]
    hand = MARKERS.index("hand")
    _, _, stats, centroids = cv2.connectedComponentsWithStats(
        DEFAULT_MARKER_CLASSES[hand].mask(cv2.cvtColor(image, cv2.COLOR_RGB2YUV)), connectivity=8
    )
    area = stats[1:, cv2.CC_STAT_AREA]
    assert area.max() == 4 and (area == 4).sum() > 3
    best = 1 + int(np.argmax(area))
    found = detect_markers(image)[hand]
    distance = np.linalg.norm(centroids[1:] - found, axis=1)
    assert 1 + int(np.argmin(distance)) == best
    assert distance.min() < 1.0


def test_tie_goes_to_the_earlier_2x2_block_not_the_earlier_pixel():
    """Two equal squares in one block row: the one starting a row lower but further left is
    OpenCV's label 1 (its first 2x2 block comes first), so it is the marker."""
    image = np.full((240, 320, 3), 128, np.uint8)
    image[11:13, 50:52] = MARKER_RGB["hand"]  # first pixel (50, 11), block (25, 5)
    image[10:12, 100:102] = MARKER_RGB["hand"]  # first pixel (100, 10), block (50, 5)
    hand = MARKERS.index("hand")
    mask = DEFAULT_MARKER_CLASSES[hand].mask(cv2.cvtColor(image, cv2.COLOR_RGB2YUV))
    centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)[3]
    found = detect_markers(image)[hand]
    assert np.allclose(found, centroids[1], atol=0.05)
    assert np.allclose(found, [50.5, 11.5], atol=0.05)


def test_sort_median_and_percentile_are_numpy_s():
    """The kernel's and the twin's order statistics give numpy's values exactly: random,
    repeated, sorted, reversed, constant and organ-pipe values (quickselect's hard cases)."""
    rng = np.random.default_rng(3)
    for n in (1, 2, 3, 4, 10, 101, 1000, 3001):
        values = rng.normal(size=n)
        values[: n // 3] = values[n // 2]  # repeated values
        pipe = np.concatenate([np.arange(n // 2), np.arange(n - n // 2)[::-1]]).astype(float)
        cases = (values, np.sort(values), np.sort(values)[::-1], np.full(n, 0.5), pipe,
                 np.round(rng.normal(size=n)))  # fmt: skip
        for case in cases:
            mine = case.copy()
            blobs._sort(mine)
            assert np.array_equal(mine, np.sort(case))
            assert blobs._median(case.copy()) == np.median(case)
            k = int(rng.integers(n))
            mine = case.copy()
            blobs._select(mine, k)
            assert mine[k] == np.sort(case)[k]
            assert (mine[:k] <= mine[k]).all() and (mine[k + 1 :] >= mine[k]).all()
            for q in (0.0, 10.0, 25.0, 50.0, 75.0, 99.0, 100.0):
                assert blobs._percentile(case.copy(), q) == np.percentile(case, q)
        columns = np.stack([values, values[::-1] * 2, -values], axis=1)
        assert np.array_equal(blobs_numpy._median(columns), np.median(columns, axis=0))
        for q in (0.0, 25.0, 50.0, 75.0, 100.0):
            assert blobs_numpy._percentile(values, q) == np.percentile(values, q)


@pytest.mark.parametrize("kernel", ["ellipse", "rect", "cross", "holes", "wide"])
def test_dilation_is_opencv_s(kernel):
    """The kernel's dilation (bit words per row up to 64 px, cell by cell beyond) is
    ``cv2.dilate`` with nothing outside the mask, for masks narrower and wider than 64 px."""
    kernels = {
        "ellipse": cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5)),
        "rect": np.ones((5, 5), np.uint8),
        "cross": cv2.getStructuringElement(cv2.MORPH_CROSS, (7, 3)),
        "holes": np.array([[1, 0, 1], [0, 1, 0], [1, 0, 1]], np.uint8),
        "wide": cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (9, 15)),
    }
    rng = np.random.default_rng(11)
    for h, w in ((1, 1), (3, 40), (20, 63), (17, 64), (9, 65), (30, 130)):
        for density in (0.02, 0.2, 0.9):
            mask = (rng.random((h, w)) < density).astype(np.uint8)
            expected = cv2.dilate(mask, kernels[kernel], borderType=cv2.BORDER_CONSTANT,
                                  borderValue=0)  # fmt: skip
            np.testing.assert_array_equal(blobs._dilate(mask, kernels[kernel]), expected)


def test_class_bits_of_tables_that_are_not_boxes():
    """Tables with holes (no box: each pixel through the tables) and nine classes (more than
    the box path's eight) give each pixel exactly the AND of its three table entries."""
    rng = np.random.default_rng(12)
    rgb = rng.integers(0, 256, (60, 90, 3), np.uint8)
    rgb.flags.writeable = False
    yuv = cv2.cvtColor(rgb, cv2.COLOR_RGB2YUV).astype(np.int64)
    for m, holes in ((3, True), (9, False)):
        luts = np.zeros((3, 256), np.uint64)
        for k in range(m):
            for c in range(3):
                lo, hi = sorted(rng.integers(0, 256, 2))
                luts[c, lo : hi + 1] |= np.uint64(1 << k)
                if holes:
                    luts[c, rng.integers(0, 256, 40)] &= ~np.uint64(1 << k)
        expected = luts[0, yuv[..., 0]] & luts[1, yuv[..., 1]] & luts[2, yuv[..., 2]]
        np.testing.assert_array_equal(blobs.class_bits(rgb, luts), expected)


def test_absent_class_and_too_many_classes():
    image = np.full((40, 50, 3), 128, np.uint8)
    assert np.isnan(detect_markers(image)).all()
    many = tuple(ColourClass(f"c{k}", (0, 1), (0, 1), (0, 1)) for k in range(65))
    with pytest.raises(ValueError, match="classes: at most 64"):
        detect_markers(image, many)


def _both(image: np.ndarray, classes=DEFAULT_MARKER_CLASSES) -> tuple[np.ndarray, np.ndarray]:
    return detect_markers(image, classes), detect_markers(image, classes, compiled=False)


def test_the_numpy_twin_finds_the_kernels_positions_bit_for_bit():
    """``compiled=False`` (``blobs_numpy``) on rendered sample frames, raw and JPEG, at the
    reference size, enlarged and shrunk (the reference grid), and on tie-laden blob fields."""
    from tpi_logs.sample.render import Renderer
    from tpi_logs.sample.world import make_demonstration

    demo = make_demonstration(5, 3, seed=0)
    renderer = Renderer(demo)
    found = 0
    for frame in range(0, demo.frames, 9):
        image = renderer.render(frame, "left")[0]
        jpeg = cv2.imdecode(cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 85])[1], 1)
        for img in (image, np.ascontiguousarray(jpeg[..., ::-1])):
            for size in (None, (480, 360), (200, 150)):
                scaled = img if size is None else cv2.resize(img, size)
                kernel, twin = _both(scaled)
                np.testing.assert_array_equal(kernel, twin)
                found += int(np.isfinite(kernel[:, 0]).sum())
    assert found > 50
    rng = np.random.default_rng(5)
    for _ in range(6):  # many equal components: the tie rule
        image = np.full((240, 320, 3), 128, np.uint8)
        for _ in range(80):
            y, x = rng.integers(0, 238), rng.integers(0, 318)
            image[y : y + rng.integers(1, 3), x : x + rng.integers(1, 3)] = MARKER_RGB["hand"]
        np.testing.assert_array_equal(*_both(image))


def test_the_numpy_twin_with_many_classes_and_none_present():
    """More than 8 classes (wider bit tables) and a frame without any class pixel."""
    rng = np.random.default_rng(6)
    image = rng.integers(0, 256, (120, 160, 3), np.uint8)
    many = tuple(
        ColourClass(f"c{k}", (0, 255), (8 * k, 8 * k + 20), (0, 255), min_area=3) for k in range(20)
    )
    kernel, twin = _both(image, many)
    np.testing.assert_array_equal(kernel, twin)
    assert np.isfinite(kernel).any()
    flat = np.full((40, 50, 3), 128, np.uint8)
    assert np.isnan(detect_markers(flat, compiled=False)).all()
