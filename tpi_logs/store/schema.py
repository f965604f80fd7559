"""The store's file format: the SQLite schema, row checksums, making and deleting a store file."""

from __future__ import annotations

import errno
import hashlib
import os
import sqlite3
from contextlib import suppress
from pathlib import Path
from typing import Any

from tpi_logs.atomic import clean_leftovers, new_temp
from tpi_logs.errors import StoreError

SCHEMA_VERSION = 2
"""Version 2 added the ``checksum`` column of both tables (version 1 is migrated on open)."""
APPLICATION_ID = 0x5450494C  # "TPIL"

SCHEMA = f"""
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

SUMMARY_COLUMNS = (
    "key, id, content_hash, experiment, subject, trial, source, topics, t_start, t_end, "
    "steps, duration, marker_names, feature_counts, document, created, checksum"
)
CHECKSUM_COLUMNS = SUMMARY_COLUMNS.removeprefix("key, ").removesuffix(", checksum").split(", ")
"""The columns of a template row its checksum covers, in order."""
ARRAY_COLUMNS = ("name", "dtype", "shape", "data")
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


def create_schema(db: sqlite3.Connection) -> None:
    for statement in SCHEMA.split(";"):
        if statement.strip():
            db.execute(statement)


def create_store(path: Path) -> None:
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
            create_schema(db)
            db.execute("COMMIT")
        finally:
            db.close()
        with suppress(FileExistsError):  # another process created the store first
            os.link(tmp, path)
    except (OSError, sqlite3.Error) as exc:
        raise StoreError(path, f"cannot create the store ({cause(exc)})") from None
    finally:
        delete_store(tmp)


def cause(exc: BaseException) -> str:
    """The cause of an SQLite or OS error in words (a full disk said plainly)."""
    text = getattr(exc, "strerror", None) or str(exc)
    if "disk is full" in text or getattr(exc, "errno", None) == errno.ENOSPC:
        return f"the disk is full: {text}"
    return text


def delete_store(path: Path) -> None:
    """Delete the store file at ``path`` with its WAL files (``-wal``, ``-shm``), if present."""
    for suffix in ("", "-wal", "-shm"):
        path.with_name(path.name + suffix).unlink(missing_ok=True)
