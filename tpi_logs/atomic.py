"""Outputs appear whole or not at all, and never replace what the command did not write.

Every output is written under a temporary sibling, ``.<name>.tpi-tmp-<pid>-<token>``, flushed to
disk and then published under its final name:

- a new name is taken *exclusively*: ``os.link`` for a file, ``renameat2(RENAME_NOREPLACE)`` for
  a folder (Linux), so of two writers racing for one name the second is refused, never silently
  lost;
- an existing file is replaced only with ``overwrite`` (``--force``), by ``os.replace``, and
  only by a file: a folder output (a ROS 2 bag, an evaluation) never replaces a file or a
  symbolic link of the user's;
- an existing folder is replaced only with ``overwrite`` *and* when ``replaceable(folder)``
  recognises it as one of the command's own kind (a ROS 2 bag, an evaluation); the swap is
  ``renameat2(RENAME_EXCHANGE)`` where available, and the old folder is removed only after it.
  Any other folder is refused.

A killed run leaves its temporary sibling behind (and, for a store, SQLite's ``-wal`` and ``-shm``
files beside it); the next :func:`atomic_path` in that folder removes every leftover whose
process id is no longer alive (:func:`clean_leftovers`).
"""

from __future__ import annotations

import errno
import functools
import os
import re
import shutil
import sys
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import TYPE_CHECKING

from tpi_logs.errors import OutputError

if TYPE_CHECKING:
    import ctypes

__all__ = [
    "Recognise",
    "atomic_path",
    "check_output",
    "check_outside",
    "clean_leftovers",
    "fsync_tree",
    "new_temp",
    "publish",
]

Recognise = Callable[[Path], bool]
"""Whether an existing folder is of the kind the command writes (so ``--force`` may replace it)."""

_TEMP = re.compile(r"^\.(?P<name>.+)\.tpi-tmp-(?P<pid>\d+)-[0-9a-f]{8}(?:-wal|-shm|-journal)?$")
"""A temporary sibling's name, or that of the WAL or journal file SQLite keeps beside it."""
_RENAME_NOREPLACE, _RENAME_EXCHANGE = 1, 2
_AT_FDCWD = -100
_APPEARED = "was created by another process while this one worked; not replaced"


def _never(_: Path) -> bool:
    return False


def new_temp(final: Path, *, folder: bool) -> Path:
    """Create (exclusively) and return a temporary sibling of ``final``, recognisably ours."""
    final = Path(final)
    while True:
        tmp = final.with_name(f".{final.name}.tpi-tmp-{os.getpid()}-{os.urandom(4).hex()}")
        try:
            if folder:
                tmp.mkdir()
            else:
                os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644))
            return tmp
        except FileExistsError:  # pragma: no cover - a 32-bit token collided
            continue


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def clean_leftovers(folder: Path) -> list[Path]:
    """Remove the temporaries of killed runs in ``folder``: ours by name, their process gone.

    Returns what was removed; errors (a read-only folder, a race with another cleaner) are
    ignored, a leftover costs space, never correctness.
    """
    removed: list[Path] = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        match = _TEMP.match(entry.name)
        if match is None or _alive(int(match["pid"])):
            continue
        path = Path(entry.path)
        with suppress(OSError):
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(path)
            else:
                path.unlink()
            removed.append(path)
    return removed


def check_output(
    final: Path, *, overwrite: bool, replaceable: Recognise = _never, folder: bool = False
) -> None:
    """Refuse ``final`` now, before any work, if publishing onto it would be refused later.

    ``folder``: the output is a folder, so an existing file or link there is not of its kind.
    """
    final = Path(final)
    if not os.path.lexists(final):
        return
    if folder and (final.is_symlink() or not final.is_dir()):
        raise OutputError(
            final,
            f"is a {'link' if final.is_symlink() else 'file'}, not a folder this command writes; "
            "refusing to replace it (choose another name)",
        )
    if final.is_dir() and not final.is_symlink():
        if not replaceable(final):
            raise OutputError(
                final, "is a folder of another kind; refusing to replace it (choose another name)"
            )
        if not overwrite:
            raise OutputError(final, "exists (use --force to replace it)")
        return
    if not overwrite:
        raise OutputError(final, "exists (use --force to overwrite)")


def check_outside(final: Path, logs: Iterable[Path], *, what: str, flag: str) -> None:
    """Refuse an output inside one of the input ``logs`` that is a folder (a ROS 2 bag): a
    command never adds files to its input. ``what`` names the log in the message ("the task
    log"), ``flag`` the option to change."""
    out = Path(final).resolve()
    for log in map(Path, logs):
        if log.is_dir() and out.is_relative_to(log.resolve()):
            raise OutputError(
                final, f"is inside {what} {log} (a ROS 2 bag folder); choose another {flag}"
            )


@functools.cache
def _libc() -> ctypes.CDLL | None:
    """The C library with ``renameat2``, loaded on first use (ctypes' import and its search for
    the library, a ``ldconfig`` process, are paid only by a command that publishes a folder or
    cannot hard-link), None where there is none."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.renameat2  # noqa: B018 - glibc >= 2.28
    except (OSError, AttributeError):
        return None
    return libc


def _renameat2(src: Path, dst: Path, flags: int) -> bool:
    """``renameat2`` with ``flags``; False where the platform or file system lacks it."""
    libc = _libc()
    if libc is None:
        return False
    if libc.renameat2(_AT_FDCWD, os.fsencode(src), _AT_FDCWD, os.fsencode(dst), flags) == 0:
        return True
    import ctypes

    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(dst))


def _take_name(tmp: Path, final: Path) -> None:
    """Move ``tmp`` to ``final``, failing with ``FileExistsError`` if ``final`` exists."""
    if tmp.is_file():
        try:
            os.link(tmp, final)
        except FileExistsError:
            raise
        except OSError:  # no hard links on this file system: rename, no-replace if possible
            pass
        else:
            tmp.unlink()
            return
    if _renameat2(tmp, final, _RENAME_NOREPLACE):
        return
    if os.path.lexists(final):  # the check-then-rename fallback of platforms without renameat2
        raise FileExistsError(errno.EEXIST, "exists", str(final))
    os.rename(tmp, final)


def _swap_folder(tmp: Path, final: Path) -> None:
    """Put the folder ``tmp`` in place of the folder ``final``; the old one ends up at ``tmp``."""
    if _renameat2(tmp, final, _RENAME_EXCHANGE):
        return
    old = new_temp(final, folder=True)
    old.rmdir()
    os.rename(final, old)
    os.rename(tmp, final)
    os.rename(old, tmp)


def fsync_tree(path: Path) -> None:
    """Flush a file, or every file of a folder, and the folders themselves, to disk."""
    path = Path(path)
    if path.is_dir():
        for root, _, files in os.walk(path):
            for name in files:
                _fsync(Path(root) / name, os.O_RDONLY)
            _fsync(Path(root), os.O_RDONLY)
    else:
        _fsync(path, os.O_RDONLY)


def _fsync(path: Path, flags: int) -> None:
    fd = os.open(path, flags)
    try:
        os.fsync(fd)
    except OSError as exc:
        if exc.errno not in (errno.EINVAL, errno.EBADF):  # folders on some file systems
            raise
    finally:
        os.close(fd)


def publish(
    tmp: Path, final: Path, *, overwrite: bool = False, replaceable: Recognise = _never
) -> None:
    """Flush ``tmp`` and put it at ``final`` under the rules of this module (see its docstring).

    Raises ``OutputError`` when ``final`` is refused; ``tmp`` is then left for the caller.
    """
    tmp, final = Path(tmp), Path(final)
    fsync_tree(tmp)
    if not overwrite and os.path.lexists(final):
        raise OutputError(final, _APPEARED)
    check_output(final, overwrite=overwrite, replaceable=replaceable, folder=tmp.is_dir())
    try:
        if not os.path.lexists(final):
            _take_name(tmp, final)
        elif final.is_dir() and not final.is_symlink():
            if tmp.is_dir():
                _swap_folder(tmp, final)
                shutil.rmtree(tmp, ignore_errors=True)  # the replaced folder, recognised as ours
            else:
                shutil.rmtree(final)
                _take_name(tmp, final)
        else:
            os.replace(tmp, final)
    except FileExistsError:
        raise OutputError(final, _APPEARED) from None
    with suppress(OSError):
        _fsync(final.parent, os.O_RDONLY)


@contextmanager
def atomic_path(
    final: Path, *, overwrite: bool = False, replaceable: Recognise = _never, folder: bool = False
) -> Iterator[Path]:
    """Yield a temporary path for ``final`` (not yet existing); on success publish it there.

    The caller writes a file or creates a folder at the yielded path. On an exception the
    temporary is removed and ``final`` is left as it was; see :func:`publish` for when ``final``
    may be replaced (``folder``: the caller will make a folder, see :func:`check_output`).
    Leftovers of killed runs beside ``final`` are removed first. A full disk or quota met while
    writing (an ``OSError`` that names no file, as ``write`` and ``flush`` raise it) is an
    :class:`OutputError` naming ``final``, or for a file inside another output's temporary
    folder (an evaluation's figures) that output's name.
    """
    final = Path(final)
    check_output(final, overwrite=overwrite, replaceable=replaceable, folder=folder)
    final.parent.mkdir(parents=True, exist_ok=True)
    clean_leftovers(final.parent)
    root = new_temp(final, folder=True)
    tmp = root / final.name
    try:
        yield tmp
        publish(tmp, final, overwrite=overwrite, replaceable=replaceable)
    except OSError as exc:
        within = any(_TEMP.match(part) for part in final.parent.parts)  # an output's own file
        if exc.filename is not None or exc.errno not in _DISK_FULL or within:
            raise
        raise OutputError(final, f"cannot write it ({exc.strerror})") from None
    finally:
        shutil.rmtree(root, ignore_errors=True)


_DISK_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
"""The errors of a write that found no room: the disk, the user's quota, the largest file."""
