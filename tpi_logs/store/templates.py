"""``TemplateStore``: an open store file (add, get, list, remove) and where it lives."""

from __future__ import annotations

import json
import os
import re
import sqlite3
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from tpi_logs.closing import Closing
from tpi_logs.errors import InvalidArgumentError, StoreError
from tpi_logs.store.rows import (
    AddResult,
    TemplateSummary,
    arrays_of,
    decode_array,
    encode_array,
    removed_summary,
    row_of,
    summary_of,
    template_from,
)
from tpi_logs.store.schema import (
    APPLICATION_ID,
    ARRAY_COLUMNS,
    CHECKSUM_COLUMNS,
    SCHEMA_VERSION,
    SUMMARY_COLUMNS,
    cause,
    create_schema,
    create_store,
    row_checksum,
)
from tpi_logs.template import Template

ID_LENGTH = 12
"""Hex characters of the content hash that make a template's short id."""
MIN_REMOVE_PREFIX = 6
"""``remove`` takes the exact id or at least this many characters of it."""
ENV_VAR = "TPI_LOGS_STORE"
_HASH = re.compile(r"[0-9a-f]{12,128}")
_PREFIX = re.compile(r"[0-9a-f]+")


def default_store_path() -> Path:
    """``$TPI_LOGS_STORE`` if set, else ``$XDG_DATA_HOME/tpi-logs/templates.sqlite``."""
    override = os.environ.get(ENV_VAR)
    if override:
        return Path(override).expanduser()
    data_home = os.environ.get("XDG_DATA_HOME", "")
    base = Path(data_home) if os.path.isabs(data_home) else Path.home() / ".local" / "share"
    return base / "tpi-logs" / "templates.sqlite"


class TemplateStore(Closing):
    """An open template store; use as a context manager (``with TemplateStore(p) as s:``).

    With ``create=False`` a missing file is an error instead of a new, empty store.
    """

    def __init__(self, path: Path | str, *, create: bool = True) -> None:
        self.path = Path(path)
        if not self.path.exists():
            if not create:
                raise StoreError(self.path, "no template store here (ingest a demonstration)")
            create_store(self.path)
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
        """Check the file is a store of a known version; give an empty SQLite file the schema.

        The file is only read until it is known to be a store (or an empty SQLite file): an
        SQLite file of another tool (a ROS 2 bag's ``.db3``, say) is refused byte for byte
        unchanged, not first switched to WAL mode.
        """
        self._check_is_store()
        if self._db.execute("PRAGMA journal_mode = WAL").fetchone()[0].lower() != "wal":
            raise StoreError(self.path, "cannot switch the store to WAL mode")
        with self._transaction():
            app_id = self._db.execute("PRAGMA application_id").fetchone()[0]
            version = self._db.execute("PRAGMA user_version").fetchone()[0]
            if app_id == 0 and version == 0:
                if self._db.execute("SELECT count(*) FROM sqlite_schema").fetchone()[0]:
                    raise StoreError(self.path, "an SQLite file, but not a tpi-logs store")
                create_schema(self._db)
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

    def _check_is_store(self) -> None:
        """Refuse an SQLite file that is neither a tpi-logs store nor empty, reading only."""
        app_id = self._db.execute("PRAGMA application_id").fetchone()[0]
        version = self._db.execute("PRAGMA user_version").fetchone()[0]
        tables = self._db.execute("SELECT count(*) FROM sqlite_schema").fetchone()[0]
        if app_id != APPLICATION_ID and (app_id, version, tables) != (0, 0, 0):
            raise StoreError(self.path, "an SQLite file, but not a tpi-logs store")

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
            f"SELECT template_key, seq, {', '.join(ARRAY_COLUMNS)} FROM arrays"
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
                    self.path, f"nothing written, the store is unchanged ({cause(exc)})"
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
        row, document = row_of(template)
        with self._transaction():
            existing = self._db.execute(
                "SELECT id FROM templates WHERE content_hash = ?", (content_hash,)
            ).fetchone()
            if existing:
                return AddResult(existing[0], created=False)
            new_id = self._free_id(content_hash)
            values = (new_id, content_hash, *row, json.dumps(document), now())
            key = self._db.execute(
                f"INSERT INTO templates ({SUMMARY_COLUMNS.removeprefix('key, ')}) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (*values, row_checksum(values)),
            ).lastrowid
            for seq, (name, value) in enumerate(arrays_of(template)):
                stored = (name, *encode_array(template.provenance.source, name, value))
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
            f"SELECT {SUMMARY_COLUMNS} FROM templates WHERE id = ?", (key,)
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
            f"SELECT {SUMMARY_COLUMNS} FROM templates WHERE substr(content_hash, 1, ?) = ? "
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
        return [removed_summary(row) for row in rows.values()]

    def _rows(self, experiment: int | None) -> list[sqlite3.Row]:
        where, args = (
            ("WHERE experiment = ?", (experiment,)) if experiment is not None else ("", ())
        )
        try:
            return self._db.execute(
                f"SELECT {SUMMARY_COLUMNS} FROM templates {where} "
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
            return summary_of(row)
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
                arrays[name] = decode_array(dtype, shape, data)
            except (ValueError, TypeError) as exc:
                raise self._corrupt(row, f"array {name!r} is unreadable ({exc})") from None
        if not arrays:
            return None
        try:
            return template_from(summary, json.loads(row["document"]), arrays)
        except (KeyError, ValueError, TypeError) as exc:
            raise self._corrupt(row, f"incomplete or inconsistent ({exc!r})") from None


def now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")
