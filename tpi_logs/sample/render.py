"""Pixels of the synthetic world: a ray-cast static scene per camera plus the arm drawn per frame.

The static scene (table, strip, waypoint patch, textured target, support box, background poster)
is ray-cast through the lens model once per log (the wall poster and the table, the same in every
scene, once per camera and lens in a process), so distortion is exact; the arm's links and the
markers are drawn on top in depth order, markers as anti-aliased discs centred exactly on their
ground-truth projections. Sensor noise is seeded per (seed, experiment, subject, frame, camera).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from tpi_logs.sample import world
from tpi_logs.sample.world import Box, Demonstration
from tpi_logs.template import CAMERAS, MARKERS, StereoCalibration
from tpi_logs.template import MARKER_RGB as MARKER_COLOURS

MARKER_RGB: tuple[tuple[int, int, int], ...] = tuple(MARKER_COLOURS[name] for name in MARKERS)
"""The marker colours in ``MARKERS`` order, as the renderer indexes them."""
LINK_RGB: tuple[tuple[int, int, int], ...] = ((112, 112, 124), (196, 168, 150), (202, 174, 156))
NOISE_SIGMA = 1.0  # grey levels
SHIFT = 4  # sub-pixel bits for cv2 drawing
LIGHT = np.array([0.3, -0.5, 0.81]) / np.linalg.norm([0.3, -0.5, 0.81])


class Label:
    """What a static pixel shows (the ground-truth segmentation of the static scene)."""

    WALL, TABLE, STRIP, PATCH, TARGET, SUPPORT = range(6)


@dataclass(frozen=True)
class StaticView:
    """The static scene seen by one camera: image (H, W, 3) uint8, labels and depth (H, W)."""

    image: np.ndarray
    labels: np.ndarray
    depth: np.ndarray


def _pattern(
    seed: int, size: int, shapes: int, scale: tuple[float, float], blur: float = 1.2
) -> np.ndarray:
    """A low-saturation texture of random rectangles and discs: corners and blobs SIFT finds."""
    rng = np.random.default_rng(seed)
    tex = np.full((size, size, 3), 128, np.uint8)
    for _ in range(shapes):
        grey = int(rng.integers(10, 246))
        tint = rng.integers(-14, 15, 3)
        colour = tuple(int(c) for c in np.clip(grey + tint, 0, 255))
        cx, cy = rng.uniform(0, size, 2)
        r = rng.uniform(*scale) * size
        if rng.random() < 0.5:
            cv2.circle(tex, (int(cx), int(cy)), int(r), colour, -1, cv2.LINE_AA)
        else:
            box = ((float(cx), float(cy)), (float(r * 2), float(r * rng.uniform(0.4, 1.6))),
                   float(rng.uniform(0, 180)))  # fmt: skip
            cv2.fillPoly(tex, [cv2.boxPoints(box).astype(np.int32)], colour, cv2.LINE_AA)
    return cv2.GaussianBlur(tex, (0, 0), blur).astype(np.float32)


@lru_cache(maxsize=1)
def _textures() -> dict[str, np.ndarray]:
    """The fixed textures of the world: the same object in every experiment, seed-independent."""
    return {
        "target_top": _pattern(11, 512, 45, (0.04, 0.12)),
        "target_side": _pattern(12, 512, 30, (0.05, 0.14)),
        "wall": _pattern(13, 1024, 90, (0.02, 0.07), blur=3.0),
    }


@lru_cache(maxsize=4)
def _rays(camera: str, lens: str = "plumb_bob") -> tuple[np.ndarray, np.ndarray]:
    """Origin (3,) and unit directions (H, W, 3) in the table frame of every raw pixel's ray
    through ``lens`` (a key of ``world.LENSES``)."""
    cal = world.LENSES[lens].camera(camera)
    u, v = np.meshgrid(np.arange(world.WIDTH, dtype=np.float64), np.arange(world.HEIGHT))
    px = np.stack([u.ravel(), v.ravel()], axis=1)[:, None, :]
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 60, 1e-10)
    if cal.distortion_model == "equidistant":
        xy = cv2.fisheye.undistortPoints(px, cal.K, cal.D, criteria=crit).reshape(-1, 2)
    else:
        xy = cv2.undistortPoints(px, cal.K, cal.D, criteria=crit).reshape(-1, 2)
    d_c = np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
    d_w = d_c @ world.R_CW
    d_w /= np.linalg.norm(d_w, axis=1, keepdims=True)
    shift = np.array([world.RIG.baseline if camera == "right" else 0.0, 0.0, 0.0])
    origin = world.to_table(shift)
    return origin, d_w.reshape(world.HEIGHT, world.WIDTH, 3)


def _hit_box(o: np.ndarray, d: np.ndarray, box: Box) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ray/box slab test: distance (inf on a miss), face axis (0-2; ``argmax`` of the entry
    distances, what a hit's face is, NaN-free there), hit point in box frame."""
    rot = box.rotation()
    centre = box.base + np.array([0.0, 0.0, box.size[2] / 2])
    ol = (o - centre) @ rot
    dl = d @ rot
    half = box.size / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - ol) / dl
        t2 = (half - ol) / dl
    tmin, tmax = np.minimum(t1, t2), np.maximum(t1, t2)
    lo, hi = (np.moveaxis(a, -1, 0) for a in (tmin, tmax))  # the three slabs, elementwise: a
    near = np.maximum(np.maximum(lo[0], lo[1]), lo[2])  # reduction over a last axis of 3 is
    far = np.minimum(np.minimum(hi[0], hi[1]), hi[2])  # ~5x slower, the same values (NaN too)
    hit = (near <= far) & (near > 0)
    t = np.where(hit, near, np.inf)
    axis = np.where((lo[0] >= lo[1]) & (lo[0] >= lo[2]), 0, np.where(lo[1] >= lo[2], 1, 2))
    return t, axis, ol + np.where(hit, near, 0.0)[..., None] * dl


def _sample(tex: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Bilinear texture lookup at texture-normalised coordinates in [0, 1]."""
    n = tex.shape[0] - 1
    mx, my = (u * n).astype(np.float32), (v * n).astype(np.float32)
    return cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)


def _in_patch(p: np.ndarray, patch: world.Patch) -> np.ndarray:
    c, s = np.cos(patch.yaw), np.sin(patch.yaw)
    dx, dy = p[..., 0] - patch.centre[0], p[..., 1] - patch.centre[1]
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    return (np.abs(lx) <= patch.size[0] / 2) & (np.abs(ly) <= patch.size[1] / 2)


@lru_cache(maxsize=4)
def _backdrop(camera: str, lens: str) -> tuple[np.ndarray, ...]:
    """What every scene shows through ``camera`` and ``lens`` (read-only, cast once): the wall
    poster and the table, as image (H, W, 3) float32, labels and depth (H, W), and the
    table-plane hit point (H, W, 3) of each pixel with the mask (H, W) of those on the table."""
    tex = _textures()
    o, d = _rays(camera, lens)
    h, w = d.shape[:2]
    rgb = np.zeros((h, w, 3), np.float32)
    labels = np.full((h, w), Label.WALL, np.uint8)

    t_wall = (world.WALL_Y - o[1]) / d[..., 1]
    p = o + t_wall[..., None] * d
    rgb[:] = _sample(tex["wall"], p[..., 0] / 2.4 + 0.5, -p[..., 2] / 2.4 + 0.4)
    depth = t_wall.copy()

    with np.errstate(divide="ignore"):
        t_tab = np.where(d[..., 2] < 0, -o[2] / d[..., 2], np.inf)
    p = o + np.where(np.isfinite(t_tab), t_tab, 0.0)[..., None] * d
    on = (
        np.isfinite(t_tab)
        & (p[..., 0] >= world.TABLE_X[0]) & (p[..., 0] <= world.TABLE_X[1])
        & (p[..., 1] >= world.TABLE_Y[0]) & (p[..., 1] <= world.TABLE_Y[1])
    )  # fmt: skip
    shade = 0.93 + 0.05 * np.sin(7.0 * p[..., 0] + 3.0 * p[..., 1])
    table = np.array([168.0, 158.0, 144.0], np.float32) * shade[..., None].astype(np.float32)
    rgb[on] = table[on]
    labels[on] = Label.TABLE
    depth[on] = t_tab[on]
    v, u = np.mgrid[0:h, 0:w]
    vignette = 1.0 - 0.25 * (((u - w / 2) / w) ** 2 + ((v - h / 2) / h) ** 2) * 2
    out = (rgb, labels, depth, p, on, vignette[..., None].astype(np.float32))
    for array in out:
        array.flags.writeable = False
    return out


def render_static(demo: Demonstration, camera: str) -> StaticView:
    """Ray-cast the static scene of ``demo`` as seen by ``camera``: the objects of its scene in
    front of the backdrop (``_backdrop``) that every scene shares."""
    lens = demo.calibration.camera(camera).distortion_model
    o, d = _rays(camera, lens)
    backdrop, wall_or_table, backdrop_depth, p, on, vignette = _backdrop(camera, lens)
    tex = _textures()
    scene = demo.scene
    rgb, labels, depth = backdrop.copy(), wall_or_table.copy(), backdrop_depth.copy()
    for patch, label in ((scene.strip, Label.STRIP), (scene.patch, Label.PATCH)):
        if patch is None:
            continue
        inside = on & _in_patch(p, patch)
        rgb[inside] = np.array(patch.colour, np.float32)
        labels[inside] = label

    for box, label in ((scene.support, Label.SUPPORT), (scene.target, Label.TARGET)):
        if box is None:
            continue
        t, axis, q = _hit_box(o, d, box)
        hit = t < depth
        sign = np.sign(np.take_along_axis(q, axis[..., None], -1)[..., 0])
        n_w = sign[..., None] * box.rotation().T[axis]  # the face's normal (one-hot) rotated
        lit = (0.55 + 0.45 * np.clip(n_w @ LIGHT, 0.0, 1.0)).astype(np.float32)[..., None]
        if label == Label.SUPPORT:
            face = np.array([150.0, 140.0, 128.0], np.float32)
        else:  # textured where the box is seen (a texture lookup is per pixel)
            uvs = (q[hit] + box.size / 2) / box.size.max()
            top = _sample(tex["target_top"], uvs[None, :, 0], uvs[None, :, 1])[0]
            side = _sample(tex["target_side"], uvs[None, :, 0] + uvs[None, :, 1],
                           1.0 - uvs[None, :, 2])[0]  # fmt: skip
            face = np.where((axis[hit] == 2)[:, None], top, side)
        rgb[hit] = face * lit[hit]
        labels[hit] = label
        depth[hit] = t[hit]

    rgb *= vignette
    return StaticView(np.clip(rgb + 0.5, 0, 255).astype(np.uint8), labels, depth)


def _focal(camera: str) -> float:
    cal = world.RIG.camera(camera)
    return float(cal.K[0, 0])


def _links(markers: np.ndarray) -> list[tuple[np.ndarray, float, int, tuple[int, ...]]]:
    """Arm links as sampled 3-D polylines: (points, radius, colour index, adjacent markers)."""
    s, e, w, h = markers
    fingers = h + 0.6 * (h - w)
    out = []
    for i, (a, b, adj) in enumerate(((s, e, (0, 1)), (e, w, (1, 2)), (w, fingers, (2, 3)))):
        pts = a + np.linspace(0.0, 1.0, 7)[:, None] * (b - a)
        out.append((pts, world.LINK_RADIUS[i], i, adj))
    return out


def _seg_dist(p: np.ndarray, poly: np.ndarray) -> float:
    """Distance from point p (2,) to a polyline (n, 2)."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-12), 0, 1)
    return float(np.min(np.linalg.norm(a + t[:, None] * ab - p, axis=1)))


def draw_arm(
    image: np.ndarray,
    markers_c: np.ndarray,
    camera: str,
    calibration: StereoCalibration = world.RIG,
) -> tuple[np.ndarray, np.ndarray]:
    """Draw the arm onto ``image`` in place; return marker pixels (4, 2) and visibility (4,)."""
    f = _focal(camera)
    depth = markers_c[:, 2]  # the same in both cameras of the parallel rig (x shifts only)
    gt = world.project(markers_c, camera, calibration)
    elements = []  # (depth key, kind, payload)
    for pts, radius, colour, adj in _links(markers_c):
        px = world.project(pts, camera, calibration)
        z = float(pts[:, 2].mean())
        width = max(2.0, 2 * radius * f / z)
        elements.append((z, "link", (px, width, colour, adj)))
    for m in range(len(markers_c)):
        adjacent = [k for k, (_, kind, p) in enumerate(elements) if kind == "link" and m in p[3]]
        key = min([depth[m] - 0.03] + [elements[k][0] - 1e-6 for k in adjacent])
        radius = max(1.5, world.MARKER_RADIUS * f / depth[m])
        elements.append((float(key), "marker", (m, radius)))
    elements.sort(key=lambda e: -e[0])

    visible = np.zeros(len(markers_c), bool)
    scale = 1 << SHIFT
    for idx, (_, kind, pay) in enumerate(elements):
        if kind == "link":
            px, width, colour, _ = pay
            pts = np.round(px * scale).astype(np.int32)
            cv2.polylines(image, [pts], False, LINK_RGB[colour], round(width), cv2.LINE_AA,
                          SHIFT)  # fmt: skip
            continue
        m, radius = pay
        c = tuple(int(v) for v in np.round(gt[m] * scale))
        r_out, r_in = round(radius * scale), round(0.6 * radius * scale)
        cv2.circle(image, c, r_out, tuple(int(0.85 * v) for v in MARKER_RGB[m]), -1, cv2.LINE_AA,
                   SHIFT)  # fmt: skip
        cv2.circle(image, c, r_in, MARKER_RGB[m], -1, cv2.LINE_AA, SHIFT)
        margin = radius + 1.0
        inside = margin <= gt[m, 0] <= world.WIDTH - 1 - margin and (
            margin <= gt[m, 1] <= world.HEIGHT - 1 - margin
        )
        covered = False
        for _, later_kind, later in elements[idx + 1 :]:
            if later_kind == "link":
                covered |= _seg_dist(gt[m], later[0]) < later[1] / 2 + radius + 1.5
            else:
                covered |= bool(np.linalg.norm(gt[later[0]] - gt[m]) < later[1] + radius + 1.5)
        visible[m] = inside and not covered and depth[m] > 0
    return gt, visible


class Renderer:
    """Renders the frames of one demonstration; the static scene is cast once per camera."""

    def __init__(self, demo: Demonstration) -> None:
        self.demo = demo
        self.static = {cam: render_static(demo, cam) for cam in CAMERAS}

    def render(self, frame: int, camera: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """RGB image (H, W, 3) uint8, ground-truth marker pixels (4, 2), visibility (4,)."""
        demo = self.demo
        image = self.static[camera].image.copy()
        gt, visible = draw_arm(image, demo.markers[frame], camera, demo.calibration)
        rng = np.random.default_rng(
            [demo.seed, demo.experiment, demo.subject, frame, CAMERAS.index(camera)]
        )
        noise = rng.normal(0.0, NOISE_SIGMA, image.shape).astype(np.float32)
        image = np.clip(image + noise + 0.5, 0, 255).astype(np.uint8)
        return image, gt, visible


def render(
    demo: Demonstration, frame: int, camera: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One frame of ``demo`` seen by ``camera``: image, ground-truth pixels (4, 2), visible (4,)."""
    return Renderer(demo).render(frame, camera)
