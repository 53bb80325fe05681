"""Output paths: safe names for files made from user text, and writability
checked before the work that fills them.

Every file or folder name the project derives from a scene's name (or any
other text from a scene file) goes through :func:`safe_name`, so a scene
named ``../../../x`` or ``/etc/passwd`` names a file inside its output
folder. A destination is checked with :func:`check_writable_file` /
:func:`check_writable_folder` before a render starts, and the error names the
user's path, not an internal temporary file.
"""

from __future__ import annotations

import os
import re
import secrets
from pathlib import Path

__all__ = ["safe_name", "OutputPathError", "check_writable_file", "check_writable_folder"]

_UNSAFE = re.compile(r"[^A-Za-z0-9_-]+")


def safe_name(name: str, *, default: str = "scene", max_length: int = 64) -> str:
    """A file or folder name made from ``name``: ASCII letters, digits, ``-``
    and ``_`` only, at most ``max_length`` characters, never empty.

    Runs of other characters (``/``, ``\\``, ``.``, spaces, NUL, non-ASCII)
    become one ``_``; leading and trailing ``_`` / ``-`` are dropped, so the
    result never starts with a dot or a dash, is never ``.`` or ``..``, and
    stays one path component. ``default`` is returned when nothing is left.
    """
    slug = _UNSAFE.sub("_", str(name)).strip("_-")
    return slug[:max_length].rstrip("_-") or default


class OutputPathError(ValueError):
    """A destination that cannot be written (exit code 2: bad input).

    ``str()`` is one line naming the user's path: ``"<what> <path>: <reason>"``.
    """

    bad_input = True

    def __init__(self, path, reason: str, *, what: str = ""):
        self.path = Path(path)
        self.reason = reason
        self.what = what
        super().__init__(f"{what + ' ' if what else ''}{self.path}: {reason}")


def _nearest_existing(path: Path) -> Path:
    p = path
    while not (p.exists() or p.is_symlink()):
        parent = p.parent
        if parent == p:
            break
        p = parent
    return p


def _probe(folder: Path) -> str | None:
    """Why no file can be created in ``folder`` (None: it can). Creates and
    removes a hidden probe file, the only honest test (root ignores modes,
    read-only mounts ignore os.access)."""
    probe = folder / f".lc-probe-{secrets.token_hex(4)}"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError as e:
        return f"is not writable ({e.strerror or e})"
    os.close(fd)
    try:
        os.unlink(probe)
    except OSError:
        pass
    return None


def _folder_problem(folder: Path) -> tuple[Path, str] | None:
    """(the path at fault, what is wrong with it) for ``folder``, or None."""
    if folder.exists() or folder.is_symlink():
        if not folder.is_dir():
            return folder, "is a file, not a folder" if folder.exists() else "is a broken link"
        reason = _probe(folder)
        return (folder, reason) if reason else None
    ancestor = _nearest_existing(folder)
    if not ancestor.is_dir():
        return ancestor, "is a file, not a folder"
    reason = _probe(ancestor)
    return (ancestor, reason) if reason else None


def check_writable_folder(folder, *, what: str = "") -> Path:
    """Check that ``folder`` is (or can be made) a folder where files can be written.

    Nothing is created: a missing folder is checked through its nearest
    existing ancestor. Returns ``Path(folder)``; raises OutputPathError
    naming ``folder`` (prefixed with ``what``, e.g. ``"--out"``).
    """
    folder = Path(folder)
    problem = _folder_problem(folder)
    if problem is not None:
        culprit, reason = problem
        raise OutputPathError(
            folder,
            reason if culprit == folder else f"cannot be created: {culprit} {reason}",
            what=what,
        )
    return folder


def check_writable_file(path, *, what: str = "") -> Path:
    """Check that the file ``path`` can be created or replaced (its folder
    need not exist yet). Nothing is created. Returns ``Path(path)``; raises
    OutputPathError naming ``path``."""
    path = Path(path)
    if path.is_dir():
        raise OutputPathError(path, "is a folder; expected a file name", what=what)
    problem = _folder_problem(path.parent)
    if problem is not None:
        culprit, reason = problem
        raise OutputPathError(path, f"cannot be written: {culprit} {reason}", what=what)
    return path
