"""The template store: one SQLite file that keeps every ingested template (paper, VI).

Location: ``--store PATH`` on the command line, else the environment variable
``TPI_LOGS_STORE``, else ``$XDG_DATA_HOME/tpi-logs/templates.sqlite`` (``XDG_DATA_HOME``
defaults to ``~/.local/share``); see :func:`default_store_path`.

Layout (schema version :data:`SCHEMA_VERSION`, kept in ``PRAGMA user_version``; the file is
marked with ``PRAGMA application_id``): table ``templates`` holds one row per template with
labels and provenance as columns, so listing and filtering are SQL queries, plus a small JSON
document of the remaining scalars; table ``arrays`` holds every numpy array of a template as
raw little-endian bytes with its dtype and shape. Nothing is pickled, so reading a store never
executes code. SQLite keeps no checksums of its own, so every template row and every array row
carries one (BLAKE2b-128 of its values, :func:`row_checksum`), verified whenever it is read: a
flipped byte is a ``StoreError`` naming the store and the template, never a changed number.
Older schema versions are migrated in place, in one transaction, when a store is opened.
The file runs in WAL mode; each template is written in one ``BEGIN IMMEDIATE`` transaction,
so a failed add leaves nothing behind and concurrent adds of the same demonstration
(identity: ``provenance.content_hash``) store it once.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import re
import sqlite3
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from tpi_logs.atomic import clean_leftovers, new_temp
from tpi_logs.closing import Closing
from tpi_logs.errors import InvalidArgumentError, StoreError
from tpi_logs.template import (
    Calibration,
    Features,
    Labels,
    Provenance,
    Role,
    Scene,
    StereoCalibration,
    Template,
    hand_index,
)

SCHEMA_VERSION = 2
"""Version 2 added the ``checksum`` column of both tables (version 1 is migrated on open)."""
APPLICATION_ID = 0x5450494C  # "TPIL"
ID_LENGTH = 12
"""Hex characters of the content hash that make a template's short id."""
MIN_REMOVE_PREFIX = 6
"""``remove`` takes the exact id or at least this many characters of it."""

ENV_VAR = "TPI_LOGS_STORE"
_HASH = re.compile(r"[0-9a-f]{12,128}")
_PREFIX = re.compile(r"[0-9a-f]+")
_ARRAY_KINDS = "biufc"  # bool, signed, unsigned, float, complex: plain numbers only

_SCHEMA = f"""
CREATE TABLE templates (
    key INTEGER PRIMARY KEY,
    id TEXT NOT NULL UNIQUE,
    content_hash TEXT NOT NULL UNIQUE,
    experiment INTEGER NOT NULL,
    subject INTEGER NOT NULL,
    trial INTEGER NOT NULL,
    source TEXT NOT NULL,
    topics TEXT NOT NULL,
    t_start INTEGER NOT NULL,
    t_end INTEGER NOT NULL,
    steps INTEGER NOT NULL,
    duration REAL NOT NULL,
    marker_names TEXT NOT NULL,
    feature_counts TEXT NOT NULL,
    document TEXT NOT NULL,
    created TEXT NOT NULL,
    checksum TEXT NOT NULL
);
CREATE INDEX templates_labels ON templates (experiment, subject, trial);
CREATE TABLE arrays (
    template_key INTEGER NOT NULL REFERENCES templates (key),
    seq INTEGER NOT NULL,
    name TEXT NOT NULL,
    dtype TEXT NOT NULL,
    shape TEXT NOT NULL,
    data BLOB NOT NULL,
    checksum TEXT NOT NULL,
    PRIMARY KEY (template_key, seq)
);
PRAGMA application_id = {APPLICATION_ID};
PRAGMA user_version = {SCHEMA_VERSION};
"""

_SUMMARY_COLUMNS = (
    "key, id, content_hash, experiment, subject, trial, source, topics, t_start, t_end, "
    "steps, duration, marker_names, feature_counts, document, created, checksum"
)
CHECKSUM_COLUMNS = _SUMMARY_COLUMNS.removeprefix("key, ").removesuffix(", checksum").split(", ")
"""The columns of a template row its checksum covers, in order."""
_ARRAY_COLUMNS = ("name", "dtype", "shape", "data")
"""The columns of an array row its checksum covers, in order."""


def row_checksum(values: tuple[Any, ...] | list[Any]) -> str:
    """BLAKE2b-128 (hex) of a row's values: each typed and length-prefixed, so none can blur.

    Integers, floats (their exact ``repr``), text and bytes are the only values a row holds.
    """
    digest = hashlib.blake2b(digest_size=16)
    for value in values:
        if isinstance(value, bytes | memoryview):
            kind, data = b"b", bytes(value)
        elif isinstance(value, str):
            kind, data = b"s", value.encode("utf-8")
        elif isinstance(value, float):
            kind, data = b"f", repr(value).encode()
        elif isinstance(value, int):
            kind, data = b"i", str(value).encode()
        else:
            raise TypeError(f"cannot checksum a {type(value).__name__}")
        digest.update(kind + len(data).to_bytes(8, "little") + data)
    return digest.hexdigest()


def default_store_path() -> Path:
    """``$TPI_LOGS_STORE`` if set, else ``$XDG_DATA_HOME/tpi-logs/templates.sqlite``."""
    override = os.environ.get(ENV_VAR)
    if override:
        return Path(override).expanduser()
    data_home = os.environ.get("XDG_DATA_HOME", "")
    base = Path(data_home) if os.path.isabs(data_home) else Path.home() / ".local" / "share"
    return base / "tpi-logs" / "templates.sqlite"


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


class TemplateStore(Closing):
    """An open template store; use as a context manager (``with TemplateStore(p) as s:``).

    With ``create=False`` a missing file is an error instead of a new, empty store.
    """

    def __init__(self, path: Path | str, *, create: bool = True) -> None:
        self.path = Path(path)
        if not self.path.exists():
            if not create:
                raise StoreError(self.path, "no template store here (ingest a demonstration)")
            _create_store(self.path)
        if self.path.is_dir():
            raise StoreError(self.path, "is a directory, not a template store")
        try:
            self._db = sqlite3.connect(self.path, timeout=60.0, isolation_level=None)
        except sqlite3.Error as exc:
            raise StoreError(self.path, f"cannot open the store ({exc})") from None
        self._db.row_factory = sqlite3.Row
        try:
            self._open()
        except sqlite3.DatabaseError as exc:
            self._db.close()
            problem = "not a tpi-logs template store" if "not a database" in str(exc) else "error"
            raise StoreError(self.path, f"{problem} ({exc})") from None
        except BaseException:
            self._db.close()
            raise

    def _open(self) -> None:
        """Check the file is a store of a known version; give an empty SQLite file the schema."""
        if self._db.execute("PRAGMA journal_mode = WAL").fetchone()[0].lower() != "wal":
            raise StoreError(self.path, "cannot switch the store to WAL mode")
        with self._transaction():
            app_id = self._db.execute("PRAGMA application_id").fetchone()[0]
            version = self._db.execute("PRAGMA user_version").fetchone()[0]
            if app_id == 0 and version == 0:
                if self._db.execute("SELECT count(*) FROM sqlite_schema").fetchone()[0]:
                    raise StoreError(self.path, "an SQLite file, but not a tpi-logs store")
                _create_schema(self._db)
                return
            if app_id != APPLICATION_ID:
                raise StoreError(self.path, "an SQLite file, but not a tpi-logs store")
            if version > SCHEMA_VERSION:
                raise StoreError(
                    self.path,
                    f"store schema version {version} is newer than this tpi-logs "
                    f"reads ({SCHEMA_VERSION}); upgrade tpi-logs",
                )
            if version == 1:
                self._migrate_from_1()
            elif version != SCHEMA_VERSION:
                raise StoreError(self.path, f"unknown store schema version {version}")

    def _migrate_from_1(self) -> None:
        """Version 1 → 2: add the checksum columns and fill them from the rows as they are."""
        db = self._db
        for table in ("templates", "arrays"):
            db.execute(f"ALTER TABLE {table} ADD COLUMN checksum TEXT NOT NULL DEFAULT ''")
        for row in db.execute(
            f"SELECT key, {', '.join(CHECKSUM_COLUMNS)} FROM templates"
        ).fetchall():
            db.execute(
                "UPDATE templates SET checksum = ? WHERE key = ?",
                (row_checksum(tuple(row)[1:]), row["key"]),
            )
        arrays = db.execute(
            f"SELECT template_key, seq, {', '.join(_ARRAY_COLUMNS)} FROM arrays"
        ).fetchall()
        for row in arrays:
            db.execute(
                "UPDATE arrays SET checksum = ? WHERE template_key = ? AND seq = ?",
                (row_checksum(tuple(row)[2:]), row["template_key"], row["seq"]),
            )
        db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")

    def close(self) -> None:
        """Close the database connection."""
        self._db.close()

    @contextmanager
    def _transaction(self) -> Iterator[None]:
        """``BEGIN IMMEDIATE`` … ``COMMIT``, ``ROLLBACK`` on any exception; waits for a writer."""
        try:
            self._db.execute("BEGIN IMMEDIATE")
        except sqlite3.Error as exc:  # still locked after the busy timeout, read-only, full
            raise StoreError(self.path, f"cannot write the store ({exc})") from None
        try:
            yield
            self._db.execute("COMMIT")
        except BaseException as exc:
            if self._db.in_transaction:
                with suppress(sqlite3.Error):  # SQLite may have rolled back already
                    self._db.execute("ROLLBACK")
            if isinstance(exc, sqlite3.Error):
                raise StoreError(
                    self.path, f"nothing written, the store is unchanged ({_cause(exc)})"
                ) from None
            raise

    def __len__(self) -> int:
        return int(self._db.execute("SELECT count(*) FROM templates").fetchone()[0])

    def add(self, template: Template) -> AddResult:
        """Store ``template`` unless its content hash is already stored (then ``created=False``)."""
        content_hash = template.provenance.content_hash
        if not isinstance(content_hash, str) or not _HASH.fullmatch(content_hash):
            raise InvalidArgumentError(
                f"{template.provenance.source}: content hash {content_hash!r} is not "
                "12-128 lowercase hex characters"
            )
        row, document = _row(template)
        with self._transaction():
            existing = self._db.execute(
                "SELECT id FROM templates WHERE content_hash = ?", (content_hash,)
            ).fetchone()
            if existing:
                return AddResult(existing[0], created=False)
            new_id = self._free_id(content_hash)
            values = (new_id, content_hash, *row, json.dumps(document), _now())
            key = self._db.execute(
                f"INSERT INTO templates ({_SUMMARY_COLUMNS.removeprefix('key, ')}) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (*values, row_checksum(values)),
            ).lastrowid
            for seq, (name, value) in enumerate(_arrays(template)):
                stored = (name, *_encode_array(template.provenance.source, name, value))
                self._db.execute(
                    "INSERT INTO arrays (template_key, seq, name, dtype, shape, data, checksum) "
                    "VALUES (?, ?, ?, ?, ?, ?, ?)",
                    (key, seq, *stored, row_checksum(stored)),
                )
        return AddResult(new_id, created=True)

    def _free_id(self, content_hash: str) -> str:
        """The shortest prefix of ``content_hash`` (at least ``ID_LENGTH``) not yet an id."""
        for length in range(ID_LENGTH, len(content_hash) + 1):
            candidate = content_hash[:length]
            if not self._db.execute(
                "SELECT 1 FROM templates WHERE id = ?", (candidate,)
            ).fetchone():
                return candidate
        raise StoreError(
            self.path, f"content hash {content_hash} collides with a stored id"
        )  # pragma: no cover

    def _resolve(self, id_or_prefix: str, *, min_prefix: int = 1) -> sqlite3.Row:
        """The summary row of the one template whose id is, or whose hash starts with, the key.

        A key shorter than ``min_prefix`` must be an exact id.
        """
        key = id_or_prefix.strip().lower()
        if not _PREFIX.fullmatch(key):
            raise StoreError(self.path, f"{id_or_prefix!r} is not a template id (hex characters)")
        exact = self._db.execute(
            f"SELECT {_SUMMARY_COLUMNS} FROM templates WHERE id = ?", (key,)
        ).fetchone()
        if exact:
            return exact
        if len(key) < min_prefix:
            raise StoreError(
                self.path,
                f"id prefix {id_or_prefix!r} is too short to remove by: give at least "
                f"{min_prefix} characters of the id, or the exact id",
            )
        rows = self._db.execute(
            f"SELECT {_SUMMARY_COLUMNS} FROM templates WHERE substr(content_hash, 1, ?) = ? "
            "ORDER BY id LIMIT 6",
            (len(key), key),
        ).fetchall()
        if not rows:
            raise StoreError(self.path, f"no template with id {id_or_prefix!r}")
        if len(rows) > 1:
            ids = ", ".join(r["id"] for r in rows[:5]) + (", ..." if len(rows) > 5 else "")
            raise StoreError(self.path, f"id {id_or_prefix!r} is ambiguous ({ids})")
        return rows[0]

    def get(self, id_or_prefix: str) -> Template:
        """The template with this id (or unique content-hash prefix); unknown → ``TpiError``."""
        row = self._resolve(id_or_prefix)
        template = self._load(row)
        if template is None:  # removed by another process between the two queries
            raise StoreError(self.path, f"no template with id {id_or_prefix!r}")
        return template

    def summary(self, id_or_prefix: str) -> TemplateSummary:
        """The summary of one template, without loading its arrays."""
        return self._verified(self._resolve(id_or_prefix))

    def summaries(self, experiment: int | None = None) -> list[TemplateSummary]:
        """Every template's summary (of one experiment if given), ordered by labels and id."""
        return [self._verified(row) for row in self._rows(experiment)]

    def templates(self, experiment: int | None = None) -> Iterator[Template]:
        """Every template (of one experiment if given), loaded one at a time, in summary order."""
        for row in self._rows(experiment):
            template = self._load(row)
            if template is not None:
                yield template

    def load_all(self, experiment: int | None = None) -> list[Template]:
        """Every template (of one experiment if given) in one list."""
        return list(self.templates(experiment))

    def remove(self, id_or_prefix: str) -> TemplateSummary:
        """Delete one template and its arrays in one transaction; return what was removed.

        The key is the exact id or at least :data:`MIN_REMOVE_PREFIX` characters of its hash.
        """
        return self.remove_many([id_or_prefix])[0]

    def remove_many(self, ids_or_prefixes: list[str]) -> list[TemplateSummary]:
        """Delete several templates in one transaction (all or none); return what was removed."""
        rows: dict[int, sqlite3.Row] = {}
        with self._transaction():
            for key in ids_or_prefixes:
                row = self._resolve(key, min_prefix=MIN_REMOVE_PREFIX)
                rows[row["key"]] = row
            for key in rows:
                self._db.execute("DELETE FROM arrays WHERE template_key = ?", (key,))
                self._db.execute("DELETE FROM templates WHERE key = ?", (key,))
        return [_removed_summary(row) for row in rows.values()]

    def _rows(self, experiment: int | None) -> list[sqlite3.Row]:
        where, args = (
            ("WHERE experiment = ?", (experiment,)) if experiment is not None else ("", ())
        )
        try:
            return self._db.execute(
                f"SELECT {_SUMMARY_COLUMNS} FROM templates {where} "
                "ORDER BY experiment, subject, trial, id",
                args,
            ).fetchall()
        except sqlite3.DatabaseError as exc:
            raise StoreError(self.path, f"cannot read the template list ({exc})") from None

    def _corrupt(self, row: sqlite3.Row, what: str) -> StoreError:
        return StoreError(
            self.path,
            f"template {row['id']}: {what} (corrupt store; remove it with "
            f"`tpi-logs templates rm {row['id']}` and ingest its log again)",
        )

    def _verified(self, row: sqlite3.Row) -> TemplateSummary:
        """The summary of a row whose checksum holds; a ``StoreError`` naming it if not."""
        if row_checksum([row[c] for c in CHECKSUM_COLUMNS]) != row["checksum"]:
            raise self._corrupt(row, "its row fails its checksum")
        try:
            return _summary(row)
        except (ValueError, TypeError) as exc:
            raise self._corrupt(row, f"unreadable row ({exc})") from None

    def _load(self, row: sqlite3.Row) -> Template | None:
        """The template of a summary row, every array checked; None if it was just removed."""
        summary = self._verified(row)
        arrays: dict[str, np.ndarray] = {}
        try:
            stored = self._db.execute(
                "SELECT name, dtype, shape, data, checksum FROM arrays "
                "WHERE template_key = ? ORDER BY seq",
                (row["key"],),
            ).fetchall()
        except sqlite3.DatabaseError as exc:
            raise self._corrupt(row, f"unreadable arrays ({exc})") from None
        for name, dtype, shape, data, checksum in stored:
            if row_checksum((name, dtype, shape, data)) != checksum:
                raise self._corrupt(row, f"array {name!r} fails its checksum")
            try:
                arrays[name] = _decode_array(dtype, shape, data)
            except (ValueError, TypeError) as exc:
                raise self._corrupt(row, f"array {name!r} is unreadable ({exc})") from None
        if not arrays:
            return None
        try:
            return _template(summary, json.loads(row["document"]), arrays)
        except (KeyError, ValueError, TypeError) as exc:
            raise self._corrupt(row, f"incomplete or inconsistent ({exc!r})") from None


def _removed_summary(row: sqlite3.Row) -> TemplateSummary:
    """What was removed; a corrupt row can still be removed (and is described as damaged)."""
    try:
        return _summary(row)
    except (ValueError, TypeError):
        return _damaged_summary(row)


def _create_schema(db: sqlite3.Connection) -> None:
    for statement in _SCHEMA.split(";"):
        if statement.strip():
            db.execute(statement)


def _create_store(path: Path) -> None:
    """Make an empty store beside ``path`` and link it into place unless one appeared meanwhile.

    Concurrent first opens thus never see a half-made file, nor race to switch it to WAL.
    """
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        clean_leftovers(path.parent)
        tmp = new_temp(path, folder=False)
    except OSError as exc:
        raise StoreError(path, f"cannot create the store ({exc.strerror})") from None
    try:
        db = sqlite3.connect(tmp, isolation_level=None)
        try:
            db.execute("PRAGMA journal_mode = WAL")
            db.execute("BEGIN IMMEDIATE")
            _create_schema(db)
            db.execute("COMMIT")
        finally:
            db.close()
        with suppress(FileExistsError):  # another process created the store first
            os.link(tmp, path)
    except (OSError, sqlite3.Error) as exc:
        raise StoreError(path, f"cannot create the store ({_cause(exc)})") from None
    finally:
        delete_store(tmp)


def _cause(exc: BaseException) -> str:
    """The cause of an SQLite or OS error in words (a full disk said plainly)."""
    text = getattr(exc, "strerror", None) or str(exc)
    if "disk is full" in text or getattr(exc, "errno", None) == errno.ENOSPC:
        return f"the disk is full: {text}"
    return text


def delete_store(path: Path) -> None:
    """Delete the store file at ``path`` with its WAL files (``-wal``, ``-shm``), if present."""
    for suffix in ("", "-wal", "-shm"):
        path.with_name(path.name + suffix).unlink(missing_ok=True)


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _row(template: Template) -> tuple[tuple[Any, ...], dict[str, Any]]:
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


def _arrays(template: Template) -> Iterator[tuple[str, object]]:
    """Every array of a template with its name; ``camera/field`` names rebuild the dicts."""
    scene = template.scene
    for camera, cal in (("left", scene.calibration.left), ("right", scene.calibration.right)):
        for field in ("K", "D", "R", "P"):
            yield f"calibration/{camera}/{field}", getattr(cal, field)
    for camera, features in scene.features.items():
        yield f"features/{_camera(camera)}/points", features.points
        yield f"features/{camera}/descriptors", features.descriptors
        yield f"features/{camera}/roles", features.roles
    for camera, start in scene.start.items():
        yield f"start/{_camera(camera)}", start
    for camera, waypoints in scene.waypoints.items():
        yield f"waypoints/{_camera(camera)}", waypoints
    for camera, path in template.paths.items():
        yield f"paths/{_camera(camera)}", path
    yield "start_3d", scene.start_3d
    yield "waypoints_3d", scene.waypoints_3d
    yield "obstacles_3d", scene.obstacles_3d
    yield "stamps", template.stamps
    yield "path_3d", template.path_3d
    yield "reprojection_error", template.reprojection_error


def _camera(name: str) -> str:
    if not name or "/" in name:
        raise InvalidArgumentError(f"camera name {name!r} cannot be stored (empty or contains '/')")
    return name


def _encode_array(source: str, name: str, value: object) -> tuple[str, str, bytes]:
    """dtype string, JSON shape and C-order bytes of a plain numeric array."""
    array = np.asarray(value)
    if array.dtype.kind not in _ARRAY_KINDS:
        raise InvalidArgumentError(
            f"{source}: {name} has dtype {array.dtype}, not a plain numeric array"
        )
    return array.dtype.str, json.dumps(list(array.shape)), array.tobytes(order="C")


def _decode_array(dtype: str, shape: str, data: bytes) -> np.ndarray:
    return np.frombuffer(data, dtype=np.dtype(dtype)).reshape(json.loads(shape)).copy()


def _per_camera(arrays: dict[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    """The ``prefix/camera`` arrays as a dict keyed by camera, in stored order."""
    return {
        name.removeprefix(prefix): array
        for name, array in arrays.items()
        if name.startswith(prefix) and "/" not in name.removeprefix(prefix)
    }


def _template(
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
        start=_per_camera(a, "start/"),
        start_3d=a["start_3d"],
        waypoints=_per_camera(a, "waypoints/"),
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
        paths=_per_camera(a, "paths/"),
        path_3d=a["path_3d"],
        reprojection_error=a["reprojection_error"],
        id=summary.id,
    )


def _summary(row: sqlite3.Row) -> TemplateSummary:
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


def _damaged_summary(row: sqlite3.Row) -> TemplateSummary:
    """What can be told of a row too damaged to parse: its id and hash."""
    return TemplateSummary(
        str(row["id"]), str(row["content_hash"]), Labels(0, 0, 0), "(corrupt row)",
        (), 0, 0, 0, 0.0, (), {}, str(row["created"]),
    )  # fmt: skip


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
