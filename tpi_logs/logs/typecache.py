"""A typestore's definitions cached on disk, its message classes made when first used.

Building rosbags' ROS 2 store imports five generated modules of dataclasses (every stock type
of every distribution up to the one asked for) and parsing our ``.msg`` files runs rosbags'
parser: a sixth of a second or more at every start of a command that reads or writes a log,
for the dozen types it uses. So the first build stores the store's definitions (plain data) as
JSON beside the package's bytecode (else under ``$XDG_CACHE_HOME/tpi-logs``), keyed by the
rosbags version, the store and the text of every ``.msg`` file; later processes load them and
make a type's class with rosbags' own code generator when it is first asked for. Nothing
writable: no cache, the store is built as before. A damaged cache file is rebuilt.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from rosbags.interfaces import Nodetype
from rosbags.typesys.codegen import generate_python_code
from rosbags.typesys.store import Typestore

__all__ = ["cache_folders", "cached_typestore"]

_FORMAT = 1  # of the cache file: bump when its layout changes


class _LazyTypes(dict):  # type: ignore[type-arg]
    """``Typestore.types``: a message class is generated the first time it is looked up."""

    def __init__(self, fielddefs: dict[str, Any]) -> None:
        super().__init__()
        self._fielddefs = fielddefs

    def __missing__(self, name: str) -> type:
        if name not in self._fielddefs:
            raise KeyError(name)
        namespace: dict[str, Any] = {}
        exec(generate_python_code({name: self._fielddefs[name]}), namespace)
        cls = namespace[name.replace("/", "__")]
        self[name] = cls
        return cls

    def __contains__(self, name: object) -> bool:
        return dict.__contains__(self, name) or name in self._fielddefs

    def get(self, name: str, default: Any = None) -> Any:
        if name not in self:
            return default
        return self[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._fielddefs)

    def __len__(self) -> int:
        return len(self._fielddefs)

    def keys(self) -> Any:
        return self._fielddefs.keys()

    def values(self) -> Any:
        return [self[name] for name in self._fielddefs]

    def items(self) -> Any:
        return [(name, self[name]) for name in self._fielddefs]


def _desc(value: Any) -> tuple[Any, Any]:
    """A field descriptor back from JSON: ``(Nodetype, argument)`` as rosbags builds it."""
    kind, arg = Nodetype(value[0]), value[1]
    if kind == Nodetype.BASE:
        return kind, (arg[0], arg[1])
    if kind == Nodetype.NAME:
        return kind, arg
    return kind, (_desc(arg[0]), arg[1])  # ARRAY or SEQUENCE: (element, length or bound)


def _fielddefs(data: dict[str, Any]) -> dict[str, Any]:
    return {
        name: (
            [(c[0], c[1], c[2]) for c in consts],
            [(f[0], _desc(f[1])) for f in fields],
        )
        for name, (consts, fields) in data.items()
    }


def cache_folders() -> list[Path]:
    """Where tpi-logs keeps its caches, first choice first: beside the package's bytecode, else
    under ``$XDG_CACHE_HOME/tpi-logs``."""
    here = Path(__file__).resolve().parent / "__pycache__"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return [here, Path(xdg) / "tpi-logs"]


@functools.cache
def rosbags_version() -> str:
    """The installed rosbags' version, read from the name of its ``dist-info`` folder beside the
    package (importing ``importlib.metadata`` for it costs ~40 ms of a command's start); where
    that is not one folder, from ``importlib.metadata``."""
    import rosbags.typesys

    site = Path(rosbags.typesys.__file__).resolve().parents[2]
    found = list(site.glob("rosbags-*.dist-info"))
    if len(found) == 1:
        return found[0].name.removeprefix("rosbags-").removesuffix(".dist-info")
    from importlib.metadata import version

    return version("rosbags")


def _key(store: str, texts: dict[str, str]) -> str:
    digest = hashlib.sha256(f"{_FORMAT}\0{rosbags_version()}\0{store}".encode())
    for name in sorted(texts):
        digest.update(f"\0{name}\0{texts[name]}".encode())
    return digest.hexdigest()[:16]


def _load(name: str) -> dict[str, Any] | None:
    for folder in cache_folders():
        try:
            return _fielddefs(json.loads((folder / name).read_text(encoding="utf-8")))
        except (OSError, ValueError, KeyError, IndexError, TypeError):
            continue
    return None


def _save(name: str, fielddefs: dict[str, Any]) -> None:
    data = json.dumps(fielddefs)  # tuples become lists, Nodetype its int
    for folder in cache_folders():
        tmp = folder / f".{name}.{os.getpid()}.tmp"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            tmp.write_text(data, encoding="utf-8")
            os.replace(tmp, folder / name)
            return
        except OSError:
            tmp.unlink(missing_ok=True)


def cached_typestore(
    store: str, texts: dict[str, str], build: Callable[[], Typestore]
) -> Typestore:
    """The typestore ``build()`` makes for ``store`` with the ``.msg`` ``texts`` registered,
    from the cache when it holds it (classes made on first use), else built and cached."""
    name = f"typestore-{store}-{_key(store, texts)}.json"
    fielddefs = _load(name)
    if fielddefs is None:
        types = build()
        _save(name, types.fielddefs)
        return types
    types = Typestore()
    types.fielddefs = fielddefs
    types.types = _LazyTypes(fielddefs)
    return types
