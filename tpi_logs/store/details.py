"""What ``templates show`` prints of one template."""

from __future__ import annotations

from typing import Any

import numpy as np

from tpi_logs.template import Role, Template, hand_index


def template_details(template: Template) -> dict[str, Any]:
    """What ``templates show`` prints: provenance, labels, calibration, path and feature stats."""
    scene, prov = template.scene, template.provenance
    hand = (
        template.path_3d[:, hand_index(template.marker_names), :]
        if template.path_3d.size
        else np.zeros((0, 3))
    )
    steps = len(template.stamps)
    tracked = template.reprojection_error[np.isfinite(template.reprojection_error)]
    return {
        "id": template.id,
        "labels": {
            "experiment": template.labels.experiment,
            "subject": template.labels.subject,
            "trial": template.labels.trial,
        },
        "provenance": {
            "source": prov.source,
            "topics": list(prov.topics),
            "t_start": prov.t_start,
            "t_end": prov.t_end,
            "content_hash": prov.content_hash,
        },
        "calibration": {
            "baseline_m": scene.calibration.baseline,
            **{
                camera: {
                    "size": [cal.width, cal.height],
                    "fx": float(cal.P[0, 0]),
                    "fy": float(cal.P[1, 1]),
                    "cx": float(cal.P[0, 2]),
                    "cy": float(cal.P[1, 2]),
                    "distortion_model": cal.distortion_model,
                }
                for camera, cal in (
                    ("left", scene.calibration.left),
                    ("right", scene.calibration.right),
                )
            },
        },
        "path": {
            "steps": steps,
            "duration_s": round(template.duration, 6) if steps else 0.0,  # not 3.0500000000000003
            "markers": list(template.marker_names),
            "hand_length_m": float(np.linalg.norm(np.diff(hand, axis=0), axis=1).sum()),
            "reprojection_error_px": {  # over tracked steps; NaN marks an untracked one
                "mean": float(tracked.mean()) if tracked.size else None,
                "max": float(tracked.max()) if tracked.size else None,
                "untracked": int(template.reprojection_error.size - tracked.size),
            },
        },
        "features": {
            camera: {role.name.lower(): int(np.count_nonzero(f.roles == role)) for role in Role}
            for camera, f in scene.features.items()
        },
        "waypoints": len(scene.waypoints_3d),
        "obstacles": len(scene.obstacles_3d),
    }
