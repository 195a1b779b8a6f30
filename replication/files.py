"""Atomic file writes (a temporary file in the same folder, then a rename: a reader never sees half a
file), and a check that an output folder can be written before long work starts."""

from __future__ import annotations

import gzip
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write_bytes", "atomic_write_maybe_gzipped", "atomic_write_text", "check_writable", "stored_bytes"]


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (creating its folder); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())  # the data is on disk before the rename makes it visible
        os.chmod(tmp, 0o644)  # mkstemp's 0600 is for secrets, not for artefacts
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def stored_bytes(path: str | Path, data: bytes) -> bytes:
    """The bytes that hold ``data`` at ``path``: gzip-compressed when it ends in ``.gz``, with no name
    or time in the gzip header, so that the same data give the same bytes on every rerun."""
    return gzip.compress(data, compresslevel=9, mtime=0) if Path(path).suffix == ".gz" else data


def atomic_write_maybe_gzipped(path: str | Path, data: bytes) -> Path:
    """:func:`atomic_write_bytes` of :func:`stored_bytes` (gzip-compressed when ``path`` ends in ``.gz``)."""
    return atomic_write_bytes(path, stored_bytes(path, data))


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def check_writable(directory: str | Path) -> None:
    """Raise ValueError now, not after training, if ``directory`` cannot be created or written."""
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = directory / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        raise ValueError(f"output directory {str(directory)!r} cannot be written ({err.strerror or err})") from None
