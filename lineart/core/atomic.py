"""Atomic file output: write a temporary file beside the destination, then rename it.

A failed write never leaves a partial file and never replaces an existing one.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from lineart.core.errors import OutputError


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically. Raises ``OutputError`` with a one-line reason."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    try:
        if path.is_dir():
            raise OutputError(f"cannot write {path}: it is a directory")
        if directory.exists() and not directory.is_dir():
            raise OutputError(f"cannot write {path}: {directory} is a file, not a directory")
        if not directory.is_dir():
            raise OutputError(f"cannot write {path}: directory {directory} does not exist")
    except OSError as exc:  # a name too long, a broken mount, ...
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
    tmp_name = None
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp_name, 0o644)
        os.replace(tmp_name, path)
        tmp_name = None
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
    finally:
        if tmp_name is not None:
            try:
                os.unlink(tmp_name)
            except OSError:
                pass


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))
