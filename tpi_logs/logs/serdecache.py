"""The bytecode of rosbags' generated (de)serialisers cached on disk, so a process does not
compile it again.

rosbags makes six functions per message type the first time a process (de)serialises one (CDR
and ROS 1, both ways, and their sizes): Python source that it compiles with ``exec``. For the
twenty-odd types a ``plan`` reads and writes, compiling is ~0.1 s of CPU at every start. Once
``cache_serde_bytecode()`` is called, rosbags' ``compile_lines`` runs the same source through
a table of code objects keyed by the source's hash, loaded (``marshal``) from a file beside
the package's bytecode (else under ``$XDG_CACHE_HOME/tpi-logs``) and written back at exit when
it gained entries (merged with what other processes wrote meanwhile; temporary file, then
rename). The functions are rosbags' own, run from the same source: only the compile is saved.
Nothing writable, a damaged file or another rosbags layout: the source is compiled as before.
"""

from __future__ import annotations

import atexit
import hashlib
import marshal
import os
import sys
import threading
from importlib.util import module_from_spec, spec_from_loader
from pathlib import Path
from types import CodeType, ModuleType

from tpi_logs.logs import typecache

__all__ = ["cache_serde_bytecode"]

_codes: dict[bytes, CodeType] = {}
_new: dict[bytes, CodeType] = {}
_lock = threading.Lock()
_state = {"installed": False}


def _name() -> str:
    python = f"{sys.implementation.cache_tag}"
    return f"serde-{typecache.rosbags_version()}-{python}.marshal"


def _read(path: Path) -> dict[bytes, CodeType]:
    try:
        table = marshal.loads(path.read_bytes())
    except (OSError, EOFError, ValueError, TypeError):
        return {}
    if not isinstance(table, dict):
        return {}
    return {k: v for k, v in table.items() if isinstance(k, bytes) and isinstance(v, CodeType)}


def _load() -> None:
    for folder in typecache.cache_folders():
        table = _read(folder / _name())
        if table:
            _codes.update(table)
            return


def _save() -> None:
    """Write the table with this process's new entries (and any another process added)."""
    if not _new:
        return
    for folder in typecache.cache_folders():
        final = folder / _name()
        tmp = folder / f".{_name()}.{os.getpid()}.tmp"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            table = {**_read(final), **_codes, **_new}
            tmp.write_bytes(marshal.dumps(table))
            os.replace(tmp, final)
            return
        except (OSError, ValueError):
            tmp.unlink(missing_ok=True)


def _compile_lines(lines: list[str]) -> ModuleType:
    """rosbags' ``serde.utils.compile_lines``, its ``exec`` given cached bytecode."""
    source = "\n".join(lines)
    key = hashlib.blake2b(source.encode(), digest_size=16).digest()
    code = _codes.get(key)
    if code is None:
        code = compile(source, "<string>", "exec")
        with _lock:
            _codes[key] = code
            _new[key] = code
    spec = spec_from_loader("tmpmod", loader=None)
    assert spec
    module = module_from_spec(spec)
    exec(code, module.__dict__)  # rosbags' own generated code, run as rosbags runs it
    return module


def cache_serde_bytecode() -> None:
    """Route rosbags' serialiser compilation through the bytecode cache (once per process)."""
    if _state["installed"]:
        return
    _state["installed"] = True
    try:
        from rosbags.serde import cdr, ros1, utils
    except ImportError:
        return
    modules = [m for m in (cdr, ros1) if getattr(m, "compile_lines", None) is utils.compile_lines]
    if len(modules) != 2:  # another rosbags layout: leave it as it is
        return
    _load()
    for module in modules:
        module.compile_lines = _compile_lines  # type: ignore[attr-defined]
    atexit.register(_save)
