"""Atomic writes: a file (or a group of files) appears complete or not at all.

Every file the project writes goes through :func:`atomic_path` or
:func:`atomic_paths`, so a crash or a Ctrl-C never leaves a half-written
image (or report, or cache entry) at a path where a later run would take it
for a finished one.

Temporary files are named ``.<stem>.tmp-<8 hex><suffix>`` in the target's
folder (:data:`TEMP_PATTERN` matches them), so that a rename is atomic and
the leftovers of a killed process are recognisable.
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import shutil
from collections.abc import Iterator
from pathlib import Path

__all__ = [
    "atomic_path",
    "atomic_paths",
    "atomic_write_text",
    "atomic_write_bytes",
    "TEMP_PATTERN",
    "temp_path",
    "stage_dir",
    "swap_in",
    "trash_name",
]

#: The name of a temporary file made by :func:`temp_path` (group 1: the target's stem).
TEMP_PATTERN = re.compile(r"^\.(.+)\.tmp-[0-9a-f]{8}(\.[^.]*)?$")


def temp_path(target) -> Path:
    """Create an empty temporary file beside ``target`` and return its path.

    The name is ``.<stem>.tmp-<8 hex><suffix>`` (same suffix, for writers that
    go by extension); the mode is ``0o666 & ~umask`` like an ordinary new
    file (mkstemp would give 0o600).
    """
    target = Path(target)
    directory = target.parent
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot write {target}: directory {directory} does not exist")
    while True:
        tmp = directory / f".{target.stem}.tmp-{secrets.token_hex(4)}{target.suffix}"
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            return tmp
        except FileExistsError:
            continue


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_directory(directory: Path) -> None:
    """Make a rename in ``directory`` durable; best effort (not all systems allow it)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(target) -> Iterator[Path]:
    """Write a file through a temporary path that is renamed on success.

    Parameters
    ----------
    target : str or os.PathLike, the file to create or replace. Its directory
        must exist.

    Yields
    ------
    pathlib.Path of an empty temporary file ``.<stem>.tmp-<hex><suffix>`` in
    the target's directory (same suffix, for writers that go by extension).
    The body writes the whole file there (it may also replace it).

    Notes
    -----
    On normal exit the temporary file is fsynced and moved onto ``target``
    with :func:`os.replace` (atomic on POSIX), then the directory is fsynced.
    On any exception, KeyboardInterrupt included, the temporary file is
    removed and ``target`` is left as it was (absent, or the older file).
    """
    with atomic_paths(target) as (tmp,):
        yield tmp


@contextlib.contextmanager
def atomic_paths(*targets) -> Iterator[tuple[Path, ...]]:
    """Write several files that are replaced together or not at all.

    Parameters
    ----------
    *targets : str or os.PathLike, the files to create or replace (an EXR and
        its PNG, say). Their directories must exist; for a group that must
        not be seen half-replaced, put them in one directory.

    Yields
    ------
    tuple of pathlib.Path, one temporary file per target, as
    :func:`atomic_path` makes them.

    Notes
    -----
    The body writes every temporary file. Nothing at a target changes until
    the body has finished: an exception there (KeyboardInterrupt included)
    removes every temporary file and leaves every target as it was. Then each
    temporary file is fsynced and renamed onto its target in order; an old
    target is first hard-linked to a backup, so that if a later rename fails,
    the targets already replaced are put back (or removed, where there was
    none) and the group is again as it was. Between two renames another
    process can see a mixed group for an instant; no file is ever partial.
    """
    targets = [Path(t) for t in targets]
    temps: list[Path] = []
    try:
        for target in targets:
            temps.append(temp_path(target))
        yield tuple(temps)
        for tmp in temps:
            _fsync_file(tmp)
        _replace_all(temps, targets)
    except BaseException:
        for tmp in temps:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise
    for directory in dict.fromkeys(t.parent for t in targets):
        _fsync_directory(directory)


def _replace_all(temps: list[Path], targets: list[Path]) -> None:
    """Rename every temporary onto its target; on a failure undo the renames done."""
    if len(targets) == 1:
        os.replace(temps[0], targets[0])
        return
    backups: list[Path | None] = []
    done = 0
    try:
        for target in targets:
            backup = None
            if target.exists() and not target.is_dir():
                backup = _backup(target)  # the old file stays reachable until the group is in
            backups.append(backup)
        for tmp, target in zip(temps, targets):
            os.replace(tmp, target)
            done += 1
    except BaseException:
        for target, backup in zip(targets[:done], backups[:done]):
            with contextlib.suppress(OSError):
                if backup is not None:
                    os.replace(backup, target)
                else:
                    os.unlink(target)
        raise
    finally:
        for backup in backups:
            if backup is not None:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(backup)


def _backup(target: Path) -> Path:
    """A hard link (a copy where links are not supported) of ``target`` beside it."""
    while True:
        backup = target.parent / f".{target.stem}.tmp-{secrets.token_hex(4)}{target.suffix}"
        try:
            os.link(target, backup)
            return backup
        except FileExistsError:
            continue
        except OSError:
            if backup.exists():
                continue
            shutil.copy2(target, backup)
            return backup


def atomic_write_text(path, text: str, *, encoding: str = "utf-8") -> Path:
    """Write a text file atomically (see :func:`atomic_path`).

    Parameters
    ----------
    path : str or os.PathLike, the file to create or replace.
    text : str, the whole content.
    encoding : str, text encoding.

    Returns
    -------
    pathlib.Path of the written file.
    """
    path = Path(path)
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding=encoding, newline="") as f:
            f.write(text)
    return path


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write a binary file atomically (see :func:`atomic_path`); returns its path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
    return path


# ----------------------------------------------------------------------------
# Folders: built in a hidden sibling, then swapped in whole


def stage_dir(parent: Path, name: str) -> Path:
    """A new, empty hidden folder ``parent/.<name>.tmp-<8 hex>`` to build
    ``parent/<name>`` in (:func:`swap_in` moves it into place)."""
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    while True:
        tmp = parent / f".{name}.tmp-{secrets.token_hex(4)}"
        try:
            tmp.mkdir()
            return tmp
        except FileExistsError:
            continue


def trash_name(target: Path) -> Path:
    """Where :func:`swap_in` moves an old ``target`` before deleting it:
    ``.<name>.trash-<8 hex>`` beside it."""
    target = Path(target)
    return target.parent / f".{target.name}.trash-{secrets.token_hex(4)}"


def swap_in(new: Path, target: Path, *, trash: Path | None = None) -> None:
    """Move the finished folder ``new`` onto ``target``: an existing
    ``target`` is first renamed to ``trash`` (default :func:`trash_name`),
    ``new`` renamed in, then the old one deleted; if the second rename fails
    the old folder is put back. At every moment ``target`` is the old folder
    or the new one."""
    new, target = Path(new), Path(target)
    old = None
    if target.exists() or target.is_symlink():
        old = Path(trash) if trash is not None else trash_name(target)
        os.rename(target, old)
    try:
        os.rename(new, target)
    except BaseException:
        if old is not None and not target.exists():
            os.rename(old, target)  # put the old folder back
        raise
    if old is not None:
        if old.is_dir() and not old.is_symlink():
            shutil.rmtree(old, ignore_errors=True)
        else:
            old.unlink(missing_ok=True)
