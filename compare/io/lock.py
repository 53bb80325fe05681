"""One writer per output folder: an advisory lock file held while writing.

:class:`FolderLock` holds an exclusive :func:`fcntl.flock` on
``<folder>/.lighting-compare.lock``. The kernel releases it when the holder
exits, however it exits (a crash, ``kill -9``), so a lock file left behind
is stale by construction and the next writer simply takes it; a live
holder's pid, purpose and start time are in the file for the message a
second writer gets.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import time
from datetime import datetime, timezone
from pathlib import Path

__all__ = ["FolderLock", "FolderBusyError", "LOCK_NAME"]

LOCK_NAME = ".lighting-compare.lock"


class FolderBusyError(RuntimeError):
    """Another process is writing the folder (exit code 1: try again later)."""

    def __init__(self, folder, holder: dict | None, purpose: str):
        self.folder = Path(folder)
        self.holder = holder or {}
        who = "another process"
        if self.holder.get("pid"):
            who = f"another lighting-compare {self.holder.get('purpose', 'run')} (pid {self.holder['pid']}"
            who += f", since {self.holder['since']})" if self.holder.get("since") else ")"
        super().__init__(
            f"{self.folder} is being written by {who}; wait for it to finish, "
            f"or give this {purpose} another output folder"
        )


class FolderLock:
    """An exclusive lock on ``folder`` (which must exist) for one writer.

    ``FolderLock(out, purpose="report").acquire(wait=0)`` returns the held
    lock or raises :class:`FolderBusyError` (after ``wait`` seconds of
    retrying); ``release()`` (or leaving a ``with`` block) gives it up and
    removes the lock file. Works between processes and between two
    FolderLock objects of one process alike.
    """

    def __init__(self, folder, *, purpose: str = "run"):
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.purpose = purpose
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def _holder(self) -> dict | None:
        try:
            return json.loads(self.path.read_text(encoding="utf-8") or "null")
        except (OSError, ValueError):
            return None

    def acquire(self, *, wait: float = 0.0) -> "FolderLock":
        if self._fd is not None:
            return self
        deadline = time.monotonic() + wait
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                if time.monotonic() >= deadline:
                    raise FolderBusyError(self.folder, self._holder(), self.purpose) from None
                time.sleep(0.1)
                continue
            except BaseException:
                os.close(fd)
                raise
            # The holder before us removes the file as it releases: make sure
            # the file we locked is still the one at the path.
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if not same:
                os.close(fd)
                continue
            info = {
                "pid": os.getpid(),
                "purpose": self.purpose,
                "since": datetime.now(timezone.utc).astimezone().strftime("%Y-%m-%d %H:%M:%S %Z"),
            }
            os.ftruncate(fd, 0)
            os.write(fd, json.dumps(info).encode())
            self._fd = fd
            return self

    def release(self) -> None:
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.path)  # while still locked, so no one else is using it
        finally:
            os.close(fd)

    def __enter__(self) -> "FolderLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()

    def __del__(self):  # a lock never outlives its object
        with contextlib.suppress(Exception):
            if self._fd is not None:
                os.close(self._fd)
