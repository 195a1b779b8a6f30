"""Atomic file writes (a temporary file in the same folder, then a rename: a reader never sees half a
file), a check that an output folder can be written before long work starts, and the rule for
folders that a command replaces whole: only its own earlier output, never a user's folder."""

from __future__ import annotations

import gzip
import lzma
import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = [
    "OUTPUT_MARKER",
    "atomic_write_bytes",
    "atomic_write_stored",
    "atomic_write_text",
    "check_new_file",
    "check_replaceable_folder",
    "check_writable",
    "protected_reason",
    "replace_folder",
    "stored_bytes",
    "stored_content",
    "tracked_by_git",
]

OUTPUT_MARKER = ".replication-output"
"""The file that marks a folder as a command's own output (the report): only such a folder, an empty
one or a new one is ever replaced whole."""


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
    """The bytes that hold ``data`` at ``path``: xz-compressed when it ends in ``.xz`` (the studies'
    logs), gzip-compressed when it ends in ``.gz`` (with no name or time in its header), as they are
    otherwise. The same data give the same bytes on every rerun with the same compression library."""
    suffix = Path(path).suffix
    if suffix == ".xz":
        return lzma.compress(data, format=lzma.FORMAT_XZ, preset=6)
    return gzip.compress(data, compresslevel=9, mtime=0) if suffix == ".gz" else data


def stored_content(path: str | Path) -> bytes:
    """The content that ``path`` holds: the inverse of :func:`stored_bytes` (decompressed by its suffix)."""
    data = Path(path).read_bytes()
    suffix = Path(path).suffix
    if suffix == ".xz":
        return lzma.decompress(data, format=lzma.FORMAT_XZ)
    return gzip.decompress(data) if suffix == ".gz" else data


def atomic_write_stored(path: str | Path, data: bytes) -> Path:
    """:func:`atomic_write_bytes` of :func:`stored_bytes` (compressed as ``path``'s suffix says)."""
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


def protected_reason(folder: Path) -> str | None:
    """Why ``folder`` (resolved) may never be replaced whole, or None."""
    here, home = Path.cwd().resolve(), Path.home().resolve()
    if folder == Path(folder.anchor):
        return "it is the file system's root"
    if folder == home:
        return "it is your home folder"
    if folder == here or folder in here.parents:
        return "it is the current folder or holds it"
    if (folder / ".git").exists():
        return "it is a git repository"
    return None


def check_replaceable_folder(folder: str | Path, what: str = "output folder") -> None:
    """Raise ValueError, before any work, unless ``folder`` may be replaced whole: it does not exist,
    is empty, or holds :data:`OUTPUT_MARKER` (an earlier output of this package). The root, the home
    folder, the current folder and its parents, and git repositories are refused even then."""
    folder = Path(folder)
    if folder.is_symlink():
        raise ValueError(f"{what} {str(folder)!r} is a symbolic link; name a new or empty folder itself")
    resolved = folder.resolve()
    reason = protected_reason(resolved)
    if reason is not None:
        raise ValueError(f"{what} {str(folder)!r} would be replaced whole, and {reason}; name a new or empty folder")
    if not folder.exists():
        return
    if not folder.is_dir():
        raise ValueError(f"{what} {str(folder)!r} is a file, not a folder; name a new or empty folder")
    entries = sorted(p.name for p in folder.iterdir())
    if entries and OUTPUT_MARKER not in entries:
        shown = ", ".join(entries[:3]) + (", …" if len(entries) > 3 else "")
        raise ValueError(
            f"{what} {str(folder)!r} holds {len(entries)} entries that this package did not write ({shown}); "
            "it would be replaced whole: name a new or empty folder, or an earlier one of this command's"
        )


@contextmanager
def replace_folder(folder: str | Path) -> Iterator[Path]:
    """Build a folder's new content in a temporary folder beside it (yielded), then swap it in: the old
    content stays until the new one is complete, and stays as it was if the block raises. Checks
    :func:`check_replaceable_folder` first and marks the result with :data:`OUTPUT_MARKER`."""
    folder = Path(folder)
    check_replaceable_folder(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    building = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
    try:
        os.chmod(building, 0o755)  # mkdtemp's 0700 is for secrets, not for a report
        yield building
        (building / OUTPUT_MARKER).write_text("written by the atrtd3-replication package; replaced whole on rebuild\n")
        old = None
        if folder.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{folder.name}.old.", dir=folder.parent))
            folder.rename(old / folder.name)
        try:
            building.rename(folder)
        except BaseException:  # the old content goes back where it was
            if old is not None and not folder.exists():
                (old / folder.name).rename(folder)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(building, ignore_errors=True)
        raise


def check_new_file(path: str | Path, force: bool, option: str = "--output", flag: str = "--force") -> None:
    """Raise ValueError, before any work, if ``path`` exists and ``force`` is not given (or is not a file)."""
    path = Path(path)
    if path.exists() and not path.is_file():
        raise ValueError(f"{option} {str(path)!r} is not a file")
    if path.exists() and not force:
        raise ValueError(f"{option} {str(path)!r} exists; pass {flag} to replace it (or name another file)")


def _existing_folder(path: Path) -> Path:
    """The nearest folder above ``path`` that exists (a deleted run's folder may be gone whole)."""
    folder = path.parent
    while not folder.is_dir() and folder != folder.parent:
        folder = folder.parent
    return folder


def tracked_by_git(paths: list[Path], changed: bool = False) -> list[Path]:
    """Those of ``paths`` that git tracks (committed data, in the index: a tracked file deleted from the
    working tree, or whose folder was deleted, still counts), in their order; none outside a repository
    or without git. With ``changed``, only the tracked ones that differ from the index (modified or
    deleted). One git call for paths under one repository (a study's hundreds of runs)."""
    paths = [Path(p) for p in paths]
    if not paths:
        return []
    common = _existing_folder(Path(os.path.commonpath([p.absolute() for p in paths])) / "-")
    try:
        tracked = _ls_files(common, paths, changed)
    except ValueError:  # paths outside the repository of their common folder
        tracked = None
    if tracked is None:  # not one repository: ask folder by folder
        folders: dict[Path, list[Path]] = {}
        for path in paths:
            folders.setdefault(_existing_folder(path), []).append(path)
        tracked = set().union(*(_ls_files(folder, members, changed) or set() for folder, members in folders.items()))
    return [p for p in paths if p in tracked]


def _ls_files(folder: Path, paths: list[Path], changed: bool) -> set[Path] | None:
    """Those of ``paths`` (under ``folder``) that ``git ls-files`` lists, run in ``folder``; none
    without git; None outside a repository; ValueError if git fails otherwise."""
    names = [os.path.relpath(p.absolute(), folder.absolute()) for p in paths]
    flags = ["--modified", "--deleted"] if changed else []
    try:
        listed = subprocess.run(
            ["git", "-C", str(folder), "ls-files", "-z", *flags, "--", *names],
            capture_output=True,
            timeout=30,
            env={**os.environ, "GIT_OPTIONAL_LOCKS": "0"},
        )
    except (OSError, subprocess.SubprocessError):
        return set()
    if listed.returncode != 0:
        message = listed.stderr.decode(errors="replace").strip()
        if "not a git repository" in message:
            return None  # outside any repository: nothing there is committed
        raise ValueError(f"cannot tell whether the runs in {folder} are committed to git ({message})")
    found = set(listed.stdout.decode(errors="replace").split("\0"))
    return {p for p, name in zip(paths, names, strict=True) if name in found}
