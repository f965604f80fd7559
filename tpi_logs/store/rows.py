"""A template as store rows and back: the scalar columns and document, the named arrays, and
the summary a row gives without its arrays."""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from tpi_logs.errors import InvalidArgumentError
from tpi_logs.template import (
    Calibration,
    Features,
    Labels,
    Provenance,
    Scene,
    StereoCalibration,
    Template,
)

ARRAY_KINDS = "biufc"  # bool, signed, unsigned, float, complex: plain numbers only


@dataclass(frozen=True)
class AddResult:
    """The outcome of :meth:`TemplateStore.add`: the template's id and whether it is new."""

    id: str
    created: bool


@dataclass(frozen=True)
class TemplateSummary:
    """One row of ``templates list``: what a template is without loading its arrays."""

    id: str
    content_hash: str
    labels: Labels
    source: str
    topics: tuple[str, ...]
    t_start: int
    t_end: int
    steps: int
    duration: float  # s
    markers: tuple[str, ...]
    features: dict[str, int]  # per camera
    created: str  # ISO 8601, UTC

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict, labels flattened to ``experiment``/``subject``/``trial``."""
        return {
            "id": self.id,
            "content_hash": self.content_hash,
            "experiment": self.labels.experiment,
            "subject": self.labels.subject,
            "trial": self.labels.trial,
            "source": self.source,
            "topics": list(self.topics),
            "t_start": self.t_start,
            "t_end": self.t_end,
            "steps": self.steps,
            "duration": self.duration,
            "markers": list(self.markers),
            "features": self.features,
            "created": self.created,
        }


def row_of(template: Template) -> tuple[tuple[Any, ...], dict[str, Any]]:
    """The scalar columns of a template (after id and hash, before document) and its document."""
    labels, prov, scene = template.labels, template.provenance, template.scene
    calibration = scene.calibration
    document = {
        "calibration": {
            camera: {
                "width": int(cal.width),
                "height": int(cal.height),
                "distortion_model": str(cal.distortion_model),
                "frame_id": str(cal.frame_id),
            }
            for camera, cal in (("left", calibration.left), ("right", calibration.right))
        },
        "waypoint_tolerance_px": float(scene.waypoint_tolerance_px),
    }
    columns = (
        int(labels.experiment),
        int(labels.subject),
        int(labels.trial),
        str(prov.source),
        json.dumps(list(prov.topics)),
        int(prov.t_start),
        int(prov.t_end),
        len(template.stamps),
        template.duration if len(template.stamps) else 0.0,
        json.dumps(list(template.marker_names)),
        json.dumps({camera: len(f) for camera, f in scene.features.items()}),
    )
    return columns, document


def arrays_of(template: Template) -> Iterator[tuple[str, object]]:
    """Every array of a template with its name; ``camera/field`` names rebuild the dicts."""
    scene = template.scene
    for camera, cal in (("left", scene.calibration.left), ("right", scene.calibration.right)):
        for field in ("K", "D", "R", "P"):
            yield f"calibration/{camera}/{field}", getattr(cal, field)
    for camera, features in scene.features.items():
        yield f"features/{camera_name(camera)}/points", features.points
        yield f"features/{camera}/descriptors", features.descriptors
        yield f"features/{camera}/roles", features.roles
    for camera, start in scene.start.items():
        yield f"start/{camera_name(camera)}", start
    for camera, waypoints in scene.waypoints.items():
        yield f"waypoints/{camera_name(camera)}", waypoints
    for camera, path in template.paths.items():
        yield f"paths/{camera_name(camera)}", path
    yield "start_3d", scene.start_3d
    yield "waypoints_3d", scene.waypoints_3d
    yield "obstacles_3d", scene.obstacles_3d
    yield "stamps", template.stamps
    yield "path_3d", template.path_3d
    yield "reprojection_error", template.reprojection_error


def camera_name(name: str) -> str:
    if not name or "/" in name:
        raise InvalidArgumentError(f"camera name {name!r} cannot be stored (empty or contains '/')")
    return name


def encode_array(source: str, name: str, value: object) -> tuple[str, str, bytes]:
    """dtype string, JSON shape and C-order bytes of a plain numeric array."""
    array = np.asarray(value)
    if array.dtype.kind not in ARRAY_KINDS:
        raise InvalidArgumentError(
            f"{source}: {name} has dtype {array.dtype}, not a plain numeric array"
        )
    return array.dtype.str, json.dumps(list(array.shape)), array.tobytes(order="C")


def decode_array(dtype: str, shape: str, data: bytes) -> np.ndarray:
    return np.frombuffer(data, dtype=np.dtype(dtype)).reshape(json.loads(shape)).copy()


def per_camera(arrays: dict[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    """The ``prefix/camera`` arrays as a dict keyed by camera, in stored order."""
    return {
        name.removeprefix(prefix): array
        for name, array in arrays.items()
        if name.startswith(prefix) and "/" not in name.removeprefix(prefix)
    }


def template_from(
    summary: TemplateSummary, document: dict[str, Any], a: dict[str, np.ndarray]
) -> Template:
    """Rebuild a template from its summary, document and named arrays."""
    calibration = StereoCalibration(
        *(
            Calibration(
                K=a[f"calibration/{camera}/K"],
                D=a[f"calibration/{camera}/D"],
                R=a[f"calibration/{camera}/R"],
                P=a[f"calibration/{camera}/P"],
                **document["calibration"][camera],
            )
            for camera in ("left", "right")
        )
    )
    features = {
        camera: Features(points, a[f"features/{camera}/descriptors"], a[f"features/{camera}/roles"])
        for camera, points in (
            (name.split("/")[1], array)
            for name, array in a.items()
            if name.startswith("features/") and name.endswith("/points")
        )
    }
    scene = Scene(
        calibration=calibration,
        features=features,
        start=per_camera(a, "start/"),
        start_3d=a["start_3d"],
        waypoints=per_camera(a, "waypoints/"),
        waypoints_3d=a["waypoints_3d"],
        waypoint_tolerance_px=document["waypoint_tolerance_px"],
        obstacles_3d=a["obstacles_3d"],
    )
    provenance = Provenance(
        source=summary.source,
        topics=summary.topics,
        t_start=summary.t_start,
        t_end=summary.t_end,
        content_hash=summary.content_hash,
    )
    return Template(
        scene=scene,
        labels=summary.labels,
        provenance=provenance,
        marker_names=summary.markers,
        stamps=a["stamps"],
        paths=per_camera(a, "paths/"),
        path_3d=a["path_3d"],
        reprojection_error=a["reprojection_error"],
        id=summary.id,
    )


def summary_of(row: sqlite3.Row) -> TemplateSummary:
    return TemplateSummary(
        id=row["id"],
        content_hash=row["content_hash"],
        labels=Labels(row["experiment"], row["subject"], row["trial"]),
        source=row["source"],
        topics=tuple(json.loads(row["topics"])),
        t_start=row["t_start"],
        t_end=row["t_end"],
        steps=row["steps"],
        duration=row["duration"],
        markers=tuple(json.loads(row["marker_names"])),
        features=json.loads(row["feature_counts"]),
        created=row["created"],
    )


def damaged_summary(row: sqlite3.Row) -> TemplateSummary:
    """What can be told of a row too damaged to parse: its id and hash."""
    return TemplateSummary(
        str(row["id"]), str(row["content_hash"]), Labels(0, 0, 0), "(corrupt row)",
        (), 0, 0, 0, 0.0, (), {}, str(row["created"]),
    )  # fmt: skip


def removed_summary(row: sqlite3.Row) -> TemplateSummary:
    """What was removed; a corrupt row can still be removed (and is described as damaged)."""
    try:
        return summary_of(row)
    except (ValueError, TypeError):
        return damaged_summary(row)
