"""ROS 2 bags of the metadata versions rosbags' writer does not write (4 to 7), made from one it
does (8) by rewriting what the older rosbag2 releases left out, field by field.

rosbags (0.11) writes rosbag2 versions 8 and 9 only. The older versions differ in
``metadata.yaml`` and in the sqlite3 file's tables (rosbags' reader, ``Reader`` docstring):

- 4 (Foxy): QoS per topic, relative file paths; no per-file list, no ``custom_data``, no
  ``type_description_hash``, no ``ros_distro``; the .db3 has ``topics`` (with
  ``offered_qos_profiles``) and ``messages`` only: no definitions.
- 5 (Galactic, Humble): adds the per-file list (``files``); Humble's .db3 adds the ``schema``
  (version 3) and ``metadata`` tables; still no definitions.
- 6: adds ``custom_data``. 7: adds ``type_description_hash`` per topic, and the .db3 its
  ``message_definitions`` table (schema 4) as later releases keep it.

``downgrade(bag, version)`` rewrites a version 8 sqlite3 bag written by rosbags' writer in place.
"""

from __future__ import annotations

import io
import sqlite3
from pathlib import Path

from ruamel.yaml import YAML


def _yaml() -> YAML:
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    return yaml


def downgrade(bag: Path, version: int) -> Path:
    """The sqlite3 bag ``bag`` (rosbag2 version 8, rosbags' writer) as rosbag2 ``version``
    (4 to 7) would have written it: ``metadata.yaml`` and every .db3 file rewritten."""
    if version not in (4, 5, 6, 7):
        raise ValueError(f"version {version} not one of 4, 5, 6, 7")
    meta_path = bag / "metadata.yaml"
    data = _yaml().load(meta_path.read_text(encoding="utf-8"))
    info = data["rosbag2_bagfile_information"]
    assert info["version"] == 8 and info["storage_identifier"] == "sqlite3", info
    info["version"] = version
    info.pop("ros_distro", None)
    if version < 6:
        info.pop("custom_data", None)
    if version < 5:
        info.pop("files", None)
    for topic in info["topics_with_message_count"]:
        if version < 7:
            topic["topic_metadata"].pop("type_description_hash", None)
    stream = io.StringIO()
    _yaml().dump(data, stream)
    meta_path.write_text(stream.getvalue(), encoding="utf-8")
    for db in sorted(bag.glob("*.db3")):
        _downgrade_db(db, version, stream.getvalue())
    return bag


def _downgrade_db(db: Path, version: int, metadata: str) -> None:
    with sqlite3.connect(db) as conn:
        if version >= 7:
            conn.execute(
                "UPDATE metadata SET metadata_version = ?, metadata = ?", (version, metadata)
            )
            return
        conn.execute("DROP TABLE message_definitions")  # no definitions before Iron
        conn.execute(
            "CREATE TABLE topics_old(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT "
            "NULL, serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL)"
        )
        conn.execute(
            "INSERT INTO topics_old SELECT id, name, type, serialization_format, "
            "offered_qos_profiles FROM topics"
        )
        conn.execute("DROP TABLE topics")
        conn.execute("ALTER TABLE topics_old RENAME TO topics")
        if version >= 5:  # Humble's schema 3: its own distro, the metadata copy
            conn.execute("UPDATE schema SET schema_version = 3, ros_distro = 'humble'")
            conn.execute(
                "UPDATE metadata SET metadata_version = ?, metadata = ?", (version, metadata)
            )
        else:
            conn.execute("DROP TABLE schema")
            conn.execute("DROP TABLE metadata")
    with sqlite3.connect(db) as conn:
        conn.execute("VACUUM")
