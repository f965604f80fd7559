"""Templates with random arrays of realistic shapes, and a bit-exact comparison, for store tests."""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np

from tpi_logs.template import (
    MARKERS,
    Calibration,
    Features,
    Labels,
    Provenance,
    Role,
    Scene,
    StereoCalibration,
    Template,
)


def _calibration(rng: np.random.Generator, tx: float) -> Calibration:
    fx = float(rng.uniform(250, 300))
    K = np.array([[fx, 0, 160.0], [0, fx, 120.0], [0, 0, 1]])
    P = np.hstack([K, [[tx * fx], [0.0], [0.0]]])
    return Calibration(320, 240, K, rng.normal(0, 0.05, 5), np.eye(3), P, frame_id="cam")


def _features(rng: np.random.Generator, n: int) -> Features:
    return Features(
        points=rng.uniform(0, 320, (n, 2)),
        descriptors=rng.uniform(0, 255, (n, 128)).astype(np.float32),
        roles=rng.choice(np.array([int(r) for r in Role], dtype=np.uint8), n),
    )


def make_template(
    seed: int,
    *,
    experiment: int = 1,
    subject: int = 1,
    trial: int = 1,
    content_hash: str | None = None,
    steps: int | None = None,
) -> Template:
    """A template whose arrays are drawn from ``seed``; its hash is the seed's sha256 by default."""
    rng = np.random.default_rng(seed)
    p = steps if steps is not None else int(rng.integers(60, 81))
    m = len(MARKERS)
    waypoints = int(rng.integers(0, 2))
    scene = Scene(
        calibration=StereoCalibration(_calibration(rng, 0.0), _calibration(rng, -0.12)),
        features={c: _features(rng, int(rng.integers(45, 56))) for c in ("left", "right")},
        start={c: rng.uniform(0, 320, (m, 2)) for c in ("left", "right")},
        start_3d=rng.normal(0, 0.3, (m, 3)),
        waypoints={c: rng.uniform(0, 320, (waypoints, 2)) for c in ("left", "right")},
        waypoints_3d=rng.normal(0, 0.3, (waypoints, 3)),
        waypoint_tolerance_px=float(rng.uniform(2, 4)),
        obstacles_3d=rng.normal(0, 0.3, (int(rng.integers(0, 3)), 4)),
    )
    reprojection = rng.uniform(0, 1.5, (p, m))
    reprojection[rng.integers(p), rng.integers(m)] = np.nan  # an occluded step
    t0 = int(rng.integers(1_700_000_000, 1_800_000_000)) * 10**9
    stamps = t0 + np.arange(p, dtype=np.int64) * 50_000_000
    return Template(
        scene=scene,
        labels=Labels(experiment, subject, trial),
        provenance=Provenance(
            source=f"/data/demo_{seed}.mcap",
            topics=("/stereo/left/image_raw", "/stereo/right/image_raw", "/tpi/demo_info"),
            t_start=int(stamps[0]),
            t_end=int(stamps[-1]),
            content_hash=content_hash or hashlib.sha256(f"demo {seed}".encode()).hexdigest(),
        ),
        marker_names=MARKERS,
        stamps=stamps,
        paths={c: rng.uniform(0, 320, (p, m, 2)) for c in ("left", "right")},
        path_3d=rng.normal(0, 0.3, (p, m, 3)),
        reprojection_error=reprojection,
    )


def assert_same(a: object, b: object, where: str = "template") -> None:
    """Equal field by field; arrays bit-identical with the same dtype and shape."""
    assert type(a) is type(b), f"{where}: {type(a).__name__} != {type(b).__name__}"
    if isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray)
        assert (a.dtype, a.shape) == (b.dtype, b.shape), f"{where}: dtype or shape differs"
        assert a.tobytes() == b.tobytes(), f"{where}: values differ"
    elif dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            assert_same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, dict):
        assert isinstance(b, dict)
        assert list(a) == list(b), f"{where}: keys {list(a)} != {list(b)}"
        for key in a:
            assert_same(a[key], b[key], f"{where}[{key!r}]")
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"
