"""The log contract's message types: stock ROS types plus the ``.msg`` files under ``schemas/``.

The ``.msg`` text in ``schemas/`` (shipped inside the package as ``tpi_logs/logs/msg``) is the
single source: it is registered in rosbags' typestores and embedded verbatim in MCAP schema
records, so readers without our code (Foxglove, rosbags, mcap_ros2) can decode our logs.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from tpi_logs.logs.serdecache import cache_serde_bytecode
from tpi_logs.logs.typecache import cached_typestore

SCHEMA_DIR = Path(__file__).resolve().parent / "msg"
"""Root of the ``.msg`` files: ``<package>/msg/<Name>.msg`` (a link to, or copy of, schemas/)."""

SEPARATOR = "=" * 80
"""Separator between the definitions of a concatenated ``ros2msg``/``ros1msg`` text."""


@cache
def schema_texts() -> dict[str, str]:
    """``{"pkg/msg/Name": .msg text}`` for every file under ``schemas/``."""
    texts = {
        f"{path.parent.parent.name}/msg/{path.stem}": path.read_text(encoding="utf-8")
        for path in sorted(SCHEMA_DIR.glob("*/msg/*.msg"))
    }
    if not texts:
        raise RuntimeError(f"{SCHEMA_DIR}: no .msg files (package installed without schemas?)")
    return texts


def _with_ours(store: Stores) -> Typestore:
    """rosbags' ``store`` with our types registered (its definitions cached: ``typecache``)."""

    def build() -> Typestore:
        types = get_typestore(store)
        parsed: dict = {}
        for name, text in schema_texts().items():
            parsed.update(get_types_from_msg(text, name))
        types.register(parsed)
        return types

    cache_serde_bytecode()  # the store's (de)serialisers compile once per install, not per process
    return cached_typestore(store.value, schema_texts(), build)


IDL_SEPARATOR = SEPARATOR + "\nIDL: "
"""Starts each definition of a concatenated ``ros2idl`` text (MCAP, rosbag2 IDL definitions)."""


def parse_definition(text: str, msgtype: str, encoding: str = "ros2msg") -> dict:
    """The types a schema's ``text`` defines (rosbags' parsers), by its schema ``encoding``:
    ``ros2msg``/``ros1msg`` (``msgtype`` first, then ``MSG:`` sections) or ``ros2idl``."""
    if encoding != "ros2idl":
        return get_types_from_msg(text, msgtype)
    types: dict = {}
    for part in text.split(IDL_SEPARATOR)[1:]:
        types.update(get_types_from_idl(part.split("\n", 1)[1] if "\n" in part else ""))
    return types


@cache
def typestore() -> Typestore:
    """ROS 2 Humble stock types plus every type under ``schemas/`` (cached, shared)."""
    return _with_ours(Stores.ROS2_HUMBLE)


@cache
def ros1_typestore() -> Typestore:
    """ROS 1 Noetic stock types (Header with ``seq``) plus every type under ``schemas/``.

    Used only for the definitions and md5sums that ROS 1 bags carry; messages themselves are
    always built and decoded as ROS 2 shaped objects of :func:`typestore`.
    """
    return _with_ours(Stores.ROS1_NOETIC)


def _dependencies(types: Typestore, msgtype: str) -> list[str]:
    """Every message type ``msgtype`` refers to, directly or not, in first-use order."""
    seen: dict[str, None] = {}

    def visit(name: str) -> None:
        for _, desc in types.fielddefs[name][1]:
            kind, arg = desc
            if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                kind, arg = arg[0]
            if kind == Nodetype.NAME and arg not in seen:
                seen[arg] = None
                visit(arg)

    visit(msgtype)
    seen.pop(msgtype, None)
    return list(seen)


def _own_text(types: Typestore, msgtype: str, ros_version: int) -> str:
    if msgtype in schema_texts():
        return schema_texts()[msgtype].rstrip("\n")
    return types.gendefhash(msgtype, {}, ros_version)[0].rstrip("\n")


@cache
def msgdef(msgtype: str) -> str:
    """The full ``ros2msg`` definition of ``msgtype`` with its dependencies (MCAP schema data).

    Our own types are embedded with the exact text of their ``.msg`` file (comments included).
    """
    types = typestore()
    if msgtype not in types.fielddefs:
        raise KeyError(f"{msgtype}: not a known message type")
    parts = [_own_text(types, msgtype, 2)]
    for dep in _dependencies(types, msgtype):
        short = dep.replace("/msg/", "/")
        parts.append(f"{SEPARATOR}\nMSG: {short}\n{_own_text(types, dep, 2)}")
    return "\n".join(parts) + "\n"


@cache
def ros1_msgdef(msgtype: str) -> tuple[str, str]:
    """``(definition, md5sum)`` of ``msgtype`` as a ROS 1 bag connection carries it."""
    types = ros1_typestore()
    if msgtype not in types.fielddefs:
        raise KeyError(f"{msgtype}: not a known ROS 1 message type")
    return types.generate_msgdef(msgtype, ros_version=1)
