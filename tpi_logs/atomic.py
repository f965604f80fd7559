"""Write outputs to a temporary sibling and rename, so a failure never leaves a partial file."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(final: Path, *, directory: bool = False, force: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``final``; on success rename it onto ``final``.

    On an exception the temporary file or folder is removed and ``final`` is left as it was.
    With ``force=False`` an existing ``final`` is an error (``FileExistsError``).
    """
    final = Path(final)
    if final.exists() and not force:
        raise FileExistsError(f"{final}: exists (use --force to overwrite)")
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp_root = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=final.parent))
    tmp = tmp_root / final.name
    try:
        if directory:
            tmp.mkdir()
        yield tmp
        if final.is_dir() and not final.is_symlink():
            shutil.rmtree(final)
        os.replace(tmp, final)
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
