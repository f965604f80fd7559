"""Stereo calibration from files, and the check that a calibration is a rectified stereo pair.

Three file formats, chosen by content:

- ROS ``camera_calibration`` YAML (what ``cameracalibrator.py`` and ``camera_info_manager``
  write), one file per camera, left then right (a ``camera_name`` with a ``left``/``right`` word
  wins over the order). ``rectification_matrix`` and ``projection_matrix`` are used as given.
- Kalibr camchain YAML (``cam0``, ``cam1``; ``camera_model: pinhole`` with
  ``distortion_model: radtan`` or ``equidistant``; ``T_cn_cnm1`` maps cam0 points into cam1).
  cam0 is the left camera, unless ``T_cn_cnm1`` puts cam1 to its left (Kalibr numbers cameras,
  it has no sides): then cam1 is. Kalibr gives no rectification, so it is computed:
  ``cv2.stereoRectify`` (radtan) or ``cv2.fisheye.stereoRectify`` (equidistant), with zero
  disparity at infinity. ``rostopic`` entries name the image topics when no ``--left/--right``
  is given.
- OpenCV ``cv2.FileStorage`` YAML of ``cv2.stereoCalibrate``'s results (``!!opencv-matrix``):
  ``K1 D1 K2 D2`` (or the ``stereo_calib`` sample's ``M1 D1 M2 D2``), ``R T`` (camera-1 points
  into camera 2, as Kalibr's ``T_cn_cnm1``), ``image_width``/``image_height``; in one file or
  two (the sample's intrinsics.yml and extrinsics.yml). Rectified as a camchain (OpenCV's
  pinhole model).

A rectified pair has ``R``, ``P`` per camera with the right ``P[0, 3] = -fx * baseline``,
``baseline > 0`` in metres when the right camera is to the right of the left one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from tpi_logs.errors import LogError, TpiError
from tpi_logs.ingest.discover import side_of
from tpi_logs.template import CAMERAS, Calibration, StereoCalibration
from tpi_logs.vision.undistort import MODELS, pinhole_coefficients

_KALIBR_MODELS = {"radtan": "plumb_bob", "equidistant": "equidistant"}


class CalibrationFileError(TpiError):
    """A calibration file that cannot be read as a stereo calibration; names the file."""

    def __init__(self, path: Path | str, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path, self.problem = Path(path), problem

    def __reduce__(self) -> tuple[type, tuple[Path, str]]:
        """Rebuilt from the path and problem (a worker process pickles it back)."""
        return type(self), (self.path, self.problem)


@dataclass(frozen=True)
class CalibrationFiles:
    """A stereo calibration read from files, and the image topics the files name (if any)."""

    stereo: StereoCalibration
    topics: dict[str, str] = field(default_factory=dict)  # side -> image topic (Kalibr rostopic)
    sources: tuple[str, ...] = ()


def check_baseline(where: Path | str, stereo: StereoCalibration, *, files: bool = False) -> float:
    """The baseline in metres; a zero or wrong-signed right ``P[0, 3]`` is a ``LogError``.

    The pair is taken as ``normalised`` (a left ``P[0, 3]`` moved onto the right camera's).
    ``files``: the pair comes from calibration files (the hints speak of them, not of topics).
    """
    stereo = normalised(stereo)
    tx, fx = float(stereo.right.P[0, 3]), float(stereo.right.P[0, 0])
    if tx == 0.0:
        raise LogError(
            where,
            "zero baseline: the right camera's P[0,3] is 0, so the pair is not a rectified stereo "
            "pair (P[0,3] = -fx * baseline), and no /tf_static transform between the cameras' "
            "frames gives the baseline; use a stereo calibration (--calibration FILE)",
        )
    if tx > 0 and files:
        raise LogError(
            where,
            f"wrong-signed baseline: the right camera's P[0,3] is +{tx:g} (baseline "
            f"{-tx / fx:g} m), so by its calibration it sits left of the left camera: the files "
            "are given the other way round (pass the other camera's file first), or their "
            "camera_name says left and right the other way round",
        )
    if tx > 0:
        raise LogError(
            where,
            f"wrong-signed baseline: the right camera's P[0,3] is +{tx:g} (baseline "
            f"{-tx / fx:g} m), so by its calibration it sits left of the left camera: either the "
            "cameras are named the other way round (try --left and --right the other way), or "
            "the driver wrote the sign wrong (realsense-ros 2.2.20 to 2.2.24 did for infra2; "
            "with its /tf_static recorded the sign is corrected); else use a stereo calibration "
            "(--calibration FILE)",
        )
    return -tx / fx


def normalised(stereo: StereoCalibration) -> StereoCalibration:
    """The pair with the left ``P[0, 3]``, ``P[1, 3]`` zero: a left camera whose ``P`` carries an
    offset (``P[0, 3] = -fx * x``: the rig's origin is another camera, e.g. a pair calibrated
    with the names the other way round and then swapped by ``--left``/``--right``) has it moved
    onto the right camera's ``P``, the same rectified geometry seen from the left camera. A
    pair whose ``P`` differ in focal length is left as it is (not one rectified pair)."""
    left, right = stereo.left, stereo.right
    offset = left.P[:2, 3]
    if not offset.any() or not np.allclose(left.P[:, :3], right.P[:, :3], rtol=1e-6, atol=0):
        return stereo
    P_left, P_right = left.P.copy(), right.P.copy()
    P_left[:2, 3] = 0.0
    P_right[:2, 3] = right.P[:2, 3] - offset
    return StereoCalibration(replace(left, P=P_left), replace(right, P=P_right))


def _load_yaml(path: Path) -> Any:
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CalibrationFileError(path, "calibration file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationFileError(path, f"unreadable calibration file ({exc})") from None
    if text.startswith("%YAML:1"):  # OpenCV FileStorage header, plain YAML below
        text = text.split("\n", 1)[1] if "\n" in text else ""
    from ruamel.yaml import YAML, YAMLError  # lazily: only a calibration file needs it

    yaml = YAML(typ="safe", pure=True)
    for kind in ("opencv-matrix", "opencv-nd-matrix"):  # OpenCV's: rows/cols or sizes, dt, data
        yaml.constructor.add_constructor(
            f"tag:yaml.org,2002:{kind}", lambda c, node: c.construct_mapping(node, deep=True)
        )
    try:
        data = yaml.load(text)
    except YAMLError as exc:
        first = str(exc).splitlines()[0]
        raise CalibrationFileError(path, f"not YAML ({first})") from None
    if not isinstance(data, dict):
        raise CalibrationFileError(path, "not a calibration file (no YAML mapping)")
    return data


def _matrix(path: Path, data: dict[str, Any], key: str, shape: tuple[int, int]) -> np.ndarray:
    value = data.get(key)
    values = value.get("data") if isinstance(value, dict) else value
    try:
        out = np.asarray(values, dtype=np.float64).reshape(shape)
    except (TypeError, ValueError):
        raise CalibrationFileError(path, f"{key} is not a {shape[0]}x{shape[1]} matrix") from None
    if not np.isfinite(out).all():
        raise CalibrationFileError(path, f"{key} holds NaN or infinite values")
    return out


def _ros_camera(path: Path, data: dict[str, Any]) -> Calibration:
    for key in ("image_width", "image_height", "camera_matrix", "projection_matrix"):
        if key not in data:
            raise CalibrationFileError(path, f"ROS camera calibration without {key}")
    K = _matrix(path, data, "camera_matrix", (3, 3))
    P = _matrix(path, data, "projection_matrix", (3, 4))
    R = (
        _matrix(path, data, "rectification_matrix", (3, 3))
        if "rectification_matrix" in data
        else np.eye(3)
    )
    D = (
        _matrix(path, data, "distortion_coefficients", (1, -1))[0]
        if "distortion_coefficients" in data
        else np.zeros(5)
    )
    model = str(data.get("distortion_model", "plumb_bob"))
    D = _coefficients(path, model, D)
    width, height = int(data["image_width"]), int(data["image_height"])
    if width <= 0 or height <= 0 or K[0, 0] <= 0 or P[0, 0] <= 0:
        raise CalibrationFileError(path, "image size or focal length is zero")
    return Calibration(width, height, K, D, R, P, model, str(data.get("camera_name", "")))


def _coefficients(path: Path | str, model: str, D: np.ndarray) -> np.ndarray:
    """``D`` of a file's lens ``model`` as OpenCV takes it (a pinhole list zero-padded,
    ``undistort.pinhole_coefficients``); a model or length no lens has is refused."""
    if model not in MODELS:
        raise CalibrationFileError(
            path, f"distortion model {model!r} not one of {', '.join(MODELS)}"
        )
    if model == "equidistant":
        if D.size != 4:
            raise CalibrationFileError(
                path, f"equidistant distortion needs 4 coefficients, got {D.size}"
            )
        return D
    pinhole = pinhole_coefficients(D)
    if pinhole is None:
        raise CalibrationFileError(
            path,
            f"{model} distortion with {D.size} coefficients (the pinhole model has at most 14)",
        )
    return pinhole


def _kalibr_camera(
    path: Path, name: str, cam: Any
) -> tuple[np.ndarray, np.ndarray, str, tuple[int, int]]:
    if not isinstance(cam, dict):
        raise CalibrationFileError(path, f"{name} is not a camera entry")
    if cam.get("camera_model", "pinhole") != "pinhole":
        raise CalibrationFileError(
            path, f"{name}: camera model {cam.get('camera_model')!r} not supported (pinhole only)"
        )
    given = cam.get("distortion_model")
    model = _KALIBR_MODELS.get(str(given))
    if model is None:
        raise CalibrationFileError(
            path, f"{name}: distortion model {given!r} is not radtan or equidistant"
        )
    try:
        fu, fv, pu, pv = (float(v) for v in cam["intrinsics"])
        D = np.asarray(cam.get("distortion_coeffs", []), dtype=np.float64).reshape(-1)
        width, height = (int(v) for v in cam["resolution"])
    except (KeyError, TypeError, ValueError):
        raise CalibrationFileError(
            path, f"{name}: needs intrinsics [fu, fv, pu, pv] and resolution [w, h]"
        ) from None
    if model == "plumb_bob":
        D = np.concatenate([D, np.zeros(max(0, 5 - D.size))])[:5]
    D = _coefficients(path, model, D)
    K = np.array([[fu, 0, pu], [0, fv, pv], [0, 0, 1]], dtype=np.float64)
    return K, D, model, (width, height)


def _rectify(
    model: str,
    K1: np.ndarray,
    D1: np.ndarray,
    K2: np.ndarray,
    D2: np.ndarray,
    size: tuple[int, int],
    R: np.ndarray,
    t: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``R1, R2, P1, P2`` of the pair (zero disparity at infinity; no black border)."""
    if model == "equidistant":
        R1, R2, P1, P2, _ = cv2.fisheye.stereoRectify(
            K1, D1, K2, D2, size, R, t, flags=cv2.CALIB_ZERO_DISPARITY, balance=0.0, fov_scale=1.0
        )
    else:
        R1, R2, P1, P2, *_ = cv2.stereoRectify(
            K1, D1, K2, D2, size, R, t, flags=cv2.CALIB_ZERO_DISPARITY, alpha=0
        )
    return R1, R2, P1, P2


def _kalibr(path: Path, data: dict[str, Any]) -> CalibrationFiles:
    (K1, D1, m1, size1), (K2, D2, m2, size2) = (
        _kalibr_camera(path, name, data[name]) for name in ("cam0", "cam1")
    )
    if m1 != m2 or size1 != size2:
        raise CalibrationFileError(path, "cam0 and cam1 differ in distortion model or resolution")
    if "T_cn_cnm1" not in data["cam1"]:
        raise CalibrationFileError(path, "cam1 has no T_cn_cnm1 (the transform from cam0)")
    T = _matrix(path, data["cam1"], "T_cn_cnm1", (4, 4))
    R, t = np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3].reshape(3, 1))
    stereo, names = _rectified_pair(
        path, (K1, D1, K2, D2), m1, size1, R, t, ("cam0", "cam1"), "T_cn_cnm1"
    )
    topics = {
        side: str(data[name]["rostopic"])
        for side, name in zip(CAMERAS, names, strict=True)
        if "rostopic" in data[name]
    }
    return CalibrationFiles(stereo, topics, (str(path),))


def _rectified_pair(
    path: Path,
    cameras: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    model: str,
    size: tuple[int, int],
    R: np.ndarray,
    t: np.ndarray,
    names: tuple[str, str],
    transform: str,
) -> tuple[StereoCalibration, tuple[str, str]]:
    """The rectified pair of two cameras ``(K1, D1, K2, D2)`` and ``R, t`` (camera-1 points into
    camera 2), with the camera names in left, right order: the second camera is the left one
    when ``t`` puts it to the first's left (the files number cameras, they have no sides)."""
    if abs(np.linalg.det(R) - 1) > 1e-3:
        raise CalibrationFileError(path, f"{transform} does not hold a rotation")
    if not np.any(t):
        raise CalibrationFileError(path, f"zero baseline: {transform} has no translation")
    K1, D1, K2, D2 = cameras
    R1, R2, P1, P2 = _rectify(model, K1, D1, K2, D2, size, R, t)
    if P2[0, 3] > 0:  # the second camera is the left one
        names, (K1, D1, K2, D2) = (names[1], names[0]), (K2, D2, K1, D1)
        R, t = np.ascontiguousarray(R.T), np.ascontiguousarray(-R.T @ t)
        R1, R2, P1, P2 = _rectify(model, K1, D1, K2, D2, size, R, t)
    width, height = size
    left = Calibration(width, height, K1, D1, R1, P1, model, names[0])
    right = Calibration(width, height, K2, D2, R2, P2, model, names[1])
    return StereoCalibration(left, right), names


_OPENCV_KEYS = (("K1", "M1"), ("D1",), ("K2", "M2"), ("D2",), ("R",), ("T",))
"""The matrices of an OpenCV stereo calibration, each under its names (``cv2.stereoCalibrate``'s
arguments, the ``stereo_calib`` sample's)."""


def _is_opencv(data: dict[str, Any]) -> bool:
    return any(name in data for names in _OPENCV_KEYS for name in names)


def _opencv(paths: Sequence[Path], data: dict[str, Any]) -> CalibrationFiles:
    """An OpenCV stereo calibration (module doc) from the merged keys of its files."""
    path = paths[0]
    found = {}
    for names in _OPENCV_KEYS:
        name = next((n for n in names if n in data), None)
        if name is None:
            where = (
                " (one half of the two-file form? pass both: --calibration intrinsics.yml "
                "--calibration extrinsics.yml, the matrices K1/M1 D1 K2/M2 D2 in one, R T in the "
                "other)"
                if len(paths) == 1
                else f" in {' or '.join(p.name for p in paths)}"
            )
            raise CalibrationFileError(
                path, f"an OpenCV stereo calibration without {' or '.join(names)}{where}"
            )
        found[names[0]] = name
    if "image_width" not in data or "image_height" not in data:
        raise CalibrationFileError(
            path,
            "an OpenCV stereo calibration without the image size: add image_width and "
            "image_height (pixels) to it",
        )
    K1, K2, R = (_matrix(path, data, found[k], (3, 3)) for k in ("K1", "K2", "R"))
    t = _matrix(path, data, found["T"], (3, 1))
    D1, D2 = (
        _coefficients(path, "plumb_bob", _matrix(path, data, found[k], (1, -1))[0])
        for k in ("D1", "D2")
    )
    size = (int(data["image_width"]), int(data["image_height"]))
    if min(size) <= 0 or K1[0, 0] <= 0 or K2[0, 0] <= 0:
        raise CalibrationFileError(path, "image size or focal length is zero")
    stereo, _ = _rectified_pair(
        path, (K1, D1, K2, D2), "plumb_bob", size, R, t, ("camera 1", "camera 2"), "R, T"
    )
    return CalibrationFiles(stereo, {}, tuple(map(str, paths)))


ACCEPTED = (
    "one Kalibr camchain (cam0, cam1); one OpenCV cv2.FileStorage stereo calibration (K1 D1 K2 "
    "D2 R T, image_width, image_height), or two (the stereo_calib sample's intrinsics.yml with "
    "M1 D1 M2 D2 and extrinsics.yml with R T); or two ROS camera_calibration YAML files, left "
    "then right"
)
"""The forms ``--calibration`` takes, as its refusals list them."""


def load_calibration(paths: Sequence[Path | str]) -> CalibrationFiles:
    """The stereo calibration in ``paths``: one Kalibr camchain, an OpenCV stereo calibration
    (one file or two), or two ROS YAML files."""
    paths = [Path(p) for p in paths]
    if len(paths) == 1:
        data = _load_yaml(paths[0])
        if "cam0" in data and "cam1" in data:
            files = _kalibr(paths[0], data)
        elif _is_opencv(data):
            files = _opencv(paths, data)
        elif "camera_matrix" in data:
            raise CalibrationFileError(
                paths[0], "one ROS camera calibration: pass both cameras' files (left, then right)"
            )
        else:
            raise CalibrationFileError(
                paths[0],
                "neither a Kalibr camchain nor a ROS calibration nor an OpenCV stereo calibration "
                f"(--calibration takes {ACCEPTED})",
            )
    elif len(paths) == 2:
        both = [_load_yaml(path) for path in paths]
        if all(_is_opencv(data) for data in both):  # the sample's intrinsics.yml, extrinsics.yml
            return _checked(_opencv(paths, {**both[0], **both[1]}))
        opencv = [_is_opencv(data) for data in both]
        if any(opencv):  # one half of an OpenCV pair: the other file is not its partner
            half, other = paths[opencv.index(True)], paths[opencv.index(False)]
            raise CalibrationFileError(
                other,
                f"not the other half of the OpenCV stereo calibration {half.name} (K1/M1 D1 K2/M2 "
                f"D2 in one file, R T in the other); --calibration takes {ACCEPTED}",
            )
        cams = []
        for path, data in zip(paths, both, strict=True):
            if "camera_matrix" not in data:
                raise CalibrationFileError(
                    path,
                    f"not a ROS camera_calibration YAML (no camera_matrix); --calibration takes "
                    f"{ACCEPTED}",
                )
            cams.append(_ros_camera(path, data))
        named = [side_of(c.frame_id) for c in cams]
        if named == ["right", "left"]:
            cams.reverse()
            paths.reverse()
        files = CalibrationFiles(StereoCalibration(*cams), {}, tuple(map(str, paths)))
    else:
        raise TpiError(f"--calibration takes {ACCEPTED}; got {len(paths)} files")
    return _checked(files)


def _checked(files: CalibrationFiles) -> CalibrationFiles:
    """``files`` with their pair ``normalised``, once its baseline is checked."""
    check_baseline(", ".join(files.sources), files.stereo, files=True)
    return replace(files, stereo=normalised(files.stereo))
