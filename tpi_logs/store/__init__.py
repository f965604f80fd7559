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

from tpi_logs.store.details import template_details
from tpi_logs.store.rows import AddResult, TemplateSummary
from tpi_logs.store.schema import CHECKSUM_COLUMNS, SCHEMA_VERSION, delete_store, row_checksum
from tpi_logs.store.templates import TemplateStore, default_store_path

__all__ = [
    "CHECKSUM_COLUMNS",
    "SCHEMA_VERSION",
    "AddResult",
    "TemplateStore",
    "TemplateSummary",
    "default_store_path",
    "delete_store",
    "row_checksum",
    "template_details",
]
