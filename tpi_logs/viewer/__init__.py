"""Review logs, templates and plans on rerun's timeline (rerun-sdk 0.41, tested with 0.41.0).

Timelines: ``stamp`` (timestamp, the messages' header stamps; rerun keeps ``log_time`` for its
own wall clock) and ``frame`` (sequence: the frame index of a log, the step of a template/plan).

Entity layout (3-D in metres in the left optical frame; 2-D in pixels):

| entity | what |
| --- | --- |
| ``world`` | view coordinates RDF (x right, y down, z forward), static |
| ``world/rig/<camera>`` | Transform3D (right camera at the baseline) + Pinhole (CameraInfo) |
| ``world/rig/<camera>/image`` | the raw frames (Image, or EncodedImage for JPEG/PNG) |
| ``world/rig/<camera>/markers/<name>`` | markers found in the image or by a tracker (raw px) |
| ``world/rig/<camera>/tracks/<name>`` | the last ``TRACK_TAIL`` positions as a line strip |
| ``world/rig/<camera>/ground_truth/...`` | the same for ground-truth projections (toggle it) |
| ``world/markers/<name>``, ``world/tracks/<name>`` | both cameras' markers, triangulated |
| ``world/ground_truth/markers/<name>`` | true 3-D markers and their tracks; ``.../waypoints`` |
| ``world/waypoints`` | given waypoints and obstacles (``/tpi/waypoints``) |
| ``world/paths/<topic>`` | 3-D paths (``nav_msgs/msg/Path``) and poses of other topics |
| ``world/plan/...`` | an output log's ``/tpi/plan``: ``path``, ``pose``, ``markers/<name>`` |
| ``world/rig/<camera>/plan/annotations`` | its Foxglove overlays (raw px): points, lines |
| ``world/rig/<camera>/plan/...`` | a plan on the raw frames (``log_plan_on_image``, raw px): |
|  | ``route``, ``mapped``, ``control_points``, ``ipa/<iteration>``, ``cloud``, ``step`` |
| ``template/<camera>/...`` | a template (rectified px): ``path/<marker>``, ``features``, ``step`` |
| ``world/template/...`` | the template's 3-D path, start, waypoints, obstacles, ``step`` |
| ``plan/<space>/...`` | a plan: ``template``, ``mapped``, ``route``, ``cloud``, |
|  | ``control_pairs``, ``waypoints``, ``obstacles``, ``ipa/<iteration>``, ``step`` |
| ``metrics/<name>`` | scalars: APD, MSD, R², bending energy, control pairs, IPA iterations |
| ``log`` | text: what was skipped, plan warnings |

The blueprint (sent with every recording) puts the cameras and the plan's 2-D spaces side by
side on top, the 3-D view and the metrics below.
"""

from tpi_logs.viewer.layout import FRAME, STAMP, blueprint
from tpi_logs.viewer.model import log_rig, log_template
from tpi_logs.viewer.output import open_viewer, save_rrd, serve
from tpi_logs.viewer.plan import log_plan, log_plan_on_image
from tpi_logs.viewer.scene import SceneSummary, log_scene_log

__all__ = [
    "FRAME",
    "STAMP",
    "SceneSummary",
    "blueprint",
    "log_plan",
    "log_plan_on_image",
    "log_rig",
    "log_scene_log",
    "log_template",
    "open_viewer",
    "save_rrd",
    "serve",
]
