"""The report's output folder: what a report may replace there, and nothing else.

A report writes into a folder that may hold a user's own files (their scene
folder, say). Its one rule: **it never deletes or replaces a file that its
manifest does not list.** The manifest, ``<out>/.lighting-compare-report.json``,
lists every file the report wrote there (paths relative to the folder) and
the hidden staging and trash folders of a run in progress.

- Before any rendering, :meth:`ReportFolder.check` refuses (exit 2, naming the
  file) a file the report must write that exists and is not in the
  manifest: ``index.html``, the summaries, and in a scene's folder its page,
  ``comparison.json``, its scene file and whatever lies under ``images/``,
  ``maps/`` and ``plots/``. ``force`` lets the report overwrite exactly such
  files.
- A scene's folder is built in a hidden staging folder and swapped in whole.
  Files in the old folder that the manifest does not list and the new page
  does not write are moved into the new folder first, so they survive byte
  for byte; one the new page does write is refused as above, after the
  rendering, unless ``force``.
- Leftovers of a killed run (staging and trash folders) are recognised by
  their names, which only the report makes (``.<slug>.tmp-<8 hex>``,
  ``.<slug>.trash-<8 hex>``), *and* by the manifest, which records each name
  before the folder is made: a folder that merely looks like one is left
  alone.
- One run writes a folder at a time: ``<out>/.lighting-compare.lock``
  (:class:`compare.io.lock.FolderLock`) is held from before the leftovers
  are cleared until the manifest is final; a second run into the same
  folder refuses at once, touching nothing.

A folder without a manifest is a user's folder: the report adds its files
beside theirs and writes the manifest.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
from pathlib import Path

from compare.io.atomic import atomic_write_text, swap_in, trash_name
from compare.io.lock import LOCK_NAME, FolderLock
from compare.io.paths import OutputPathError, check_writable_folder

__all__ = [
    "ReportFolder",
    "MANIFEST_NAME",
    "ForeignFileError",
    "TOP_FILES",
    "PAGE_FILES",
    "PAGE_FOLDERS",
]

#: The manifest's file name, inside the report folder.
MANIFEST_NAME = ".lighting-compare-report.json"
#: What a report writes at the top of its folder.
TOP_FILES = ("index.html", "summary.csv", "summary.json", "summary.md")
#: What every scene page writes in its folder (besides its scene file), and
#: the sub-folders whose every file is the page's.
PAGE_FILES = ("index.html", "comparison.json", "scene.toml")
PAGE_FOLDERS = ("images", "maps", "plots")


class ForeignFileError(OutputPathError):
    """A file the report must write exists and its manifest does not list it (exit 2)."""

    def __init__(self, path: Path, *, forceable: bool = True):
        why = (
            "exists and was not written by a report into this folder (its manifest does not "
            "list it); move it away, choose another --out, or pass --force to replace it"
            if forceable
            else "is in the way of what the report writes there (a file where it makes a folder "
            "or a folder where it writes a file) and was not written by it; move it away or "
            "choose another --out"
        )
        super().__init__(path, why)


def _relative_files(root: Path) -> list[str]:
    """Every file, symlink and empty folder under ``root``, as paths relative to it."""
    out = []
    for dirpath, dirnames, filenames in os.walk(root):
        here = Path(dirpath)
        for name in filenames:
            out.append((here / name).relative_to(root).as_posix())
        for name in list(dirnames):
            p = here / name
            if p.is_symlink():
                out.append(p.relative_to(root).as_posix())
                dirnames.remove(name)
            elif not any(p.iterdir()):
                out.append(p.relative_to(root).as_posix())
    return out


def _page_writes(rel: str) -> bool:
    """Whether a scene page writes the file at ``rel`` (relative to its folder)."""
    first = rel.split("/", 1)[0]
    return (
        rel in PAGE_FILES or first in PAGE_FOLDERS or (rel.startswith("source.") and "/" not in rel)
    )


class ReportFolder:
    """The output folder of one report run (see the module doc). Use as a
    context manager; leaving it by an exception removes what was staged,
    keeps the manifest true and releases the lock."""

    def __init__(self, out: Path, log, *, force: bool = False):
        self.out, self.log, self.force = Path(out), log, force
        self.staged: list[tuple[Path, Path]] = []
        self.swapping = False
        self.files: set[str] = set()
        self.pending: list[str] = []
        self._had_manifest = False

    # -- the manifest --------------------------------------------------------

    @property
    def manifest_path(self) -> Path:
        return self.out / MANIFEST_NAME

    def _read_manifest(self) -> None:
        path = self.manifest_path
        self._had_manifest = path.exists()
        if not self._had_manifest:
            return
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            files, pending = data["files"], data.get("pending", [])
            if not (
                isinstance(files, list)
                and all(isinstance(f, str) for f in files)
                and isinstance(pending, list)
                and all(isinstance(f, str) for f in pending)
            ):
                raise ValueError("'files' and 'pending' must be lists of strings")
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise OutputPathError(
                path, f"is not a report manifest ({exc}); move it away or choose another --out"
            ) from None
        self.files = set(files)
        self.pending = list(pending)

    def _write_manifest(self) -> None:
        atomic_write_text(
            self.manifest_path,
            json.dumps(
                {
                    "format": 1,
                    "written_by": "lighting-compare report",
                    "files": sorted(self.files),
                    "pending": self.pending,
                },
                indent=1,
            )
            + "\n",
        )

    def _ours(self, rel: str) -> bool:
        return rel in self.files

    # -- the run ------------------------------------------------------------

    def __enter__(self) -> ReportFolder:
        check_writable_folder(self.out, what="report folder")  # before any work; names the path
        self.out.mkdir(parents=True, exist_ok=True)
        self._lock = FolderLock(self.out, purpose="report").acquire()
        try:
            self._read_manifest()
            self.remove_leftovers()
        except BaseException:
            self._lock.release()
            raise
        return self

    def remove_leftovers(self) -> None:
        """Delete the staging and trash folders the manifest lists (a killed
        run's; only while holding the lock: then no other run's staging
        folder can be among them). A hidden folder that merely looks like one
        is left alone."""
        for name in self.pending:
            p = self.out / name
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
                self.log(f"report: removed {name}, left over from an interrupted run")
        if self.pending:
            self.pending = []
            self._write_manifest()

    def check(self, slugs) -> None:
        """Before any rendering: refuse (ForeignFileError) a file the report
        must write that exists and is not the report's, unless ``force``;
        and, even with ``force``, a folder where the report writes a file or
        a file where it makes a folder (replacing either would delete what
        is not the report's)."""
        for name in TOP_FILES:
            p = self.out / name
            if p.is_dir() and not p.is_symlink():
                raise ForeignFileError(p, forceable=False)
            if (p.exists() or p.is_symlink()) and not self._ours(name) and not self.force:
                raise ForeignFileError(p)
        for slug in slugs:
            folder = self.out / slug
            if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
                if not self._ours(slug):
                    raise ForeignFileError(folder, forceable=False)
                continue
            if folder.is_dir():
                for rel in _relative_files(folder):
                    parts = rel.split("/")
                    # a folder of the user's where the page writes a file (index.html/...)
                    for k in range(1, len(parts)):
                        if "/".join(parts[:k]) in PAGE_FILES and not self._ours(f"{slug}/{rel}"):
                            raise ForeignFileError(folder / rel, forceable=False)
                    if _page_writes(rel) and not self._ours(f"{slug}/{rel}") and not self.force:
                        raise ForeignFileError(folder / rel)

    def stage(self, slug: str) -> Path:
        """A new hidden folder to write scene folder ``slug`` in, recorded in
        the manifest before it is made."""
        while True:
            tmp = self.out / f".{slug}.tmp-{secrets.token_hex(4)}"
            if not (tmp.exists() or tmp.is_symlink()):
                break
        self.pending.append(tmp.name)
        self._write_manifest()
        tmp.mkdir()
        self.staged.append((tmp, self.out / slug))
        return tmp

    def _carry_plan(self, old: Path, new: Path, slug: str) -> list:
        """The moves, [(source, target)], that carry the old folder's files
        that are not the report's into the new one; checked whole before any
        is made, so that a refusal moves nothing. One the new page writes
        too is refused unless ``force``; one the new page would replace by a
        folder, or that lies in a folder the new page replaces by a file, is
        refused always."""
        if old.is_symlink() or not old.is_dir():
            if not self._ours(slug):
                raise ForeignFileError(old, forceable=False)
            return []
        written = set(_relative_files(new))
        moves = []
        for rel in _relative_files(old):
            if self._ours(f"{slug}/{rel}"):
                continue
            parents = {"/".join(rel.split("/")[:k]) for k in range(1, rel.count("/") + 1)}
            if parents & written or any(w.startswith(rel + "/") for w in written):
                raise ForeignFileError(old / rel, forceable=False)
            if rel in written:
                if not self.force:
                    raise ForeignFileError(old / rel)
                continue  # --force: the page's file replaces it
            moves.append((old / rel, new / rel))
        return moves

    def swap_all(self) -> None:
        """Move every staged folder into place, in name order, each with the
        old folder's files that are not the report's carried over. Every
        folder's carry-over is checked before the first is moved: a user's
        file in the way refuses the run with nothing moved (a test found one
        refused halfway through a folder, its earlier files gone with the
        staged folder)."""
        staged = sorted(self.staged, key=lambda t: str(t[1]))
        plans = [
            self._carry_plan(target, tmp, target.name)
            if target.exists() or target.is_symlink()
            else []
            for tmp, target in staged
        ]
        self.swapping = True
        for (tmp, target), moves in zip(staged, plans):
            slug = target.name
            page = {f"{slug}/{rel}" for rel in _relative_files(tmp)}  # before the carry-over
            for source, destination in moves:
                destination.parent.mkdir(parents=True, exist_ok=True)
                os.rename(source, destination)
            trash = trash_name(target)
            # Recorded before the swap (old and new alike): a run killed in
            # between leaves a manifest that still covers every file of ours.
            self.pending.append(trash.name)
            self.files |= page
            self._write_manifest()
            swap_in(tmp, target, trash=trash)
            self.pending = [n for n in self.pending if n not in (tmp.name, trash.name)]
            self.files = {f for f in self.files if not f.startswith(f"{slug}/")} | page
            self._write_manifest()
        self.staged.clear()

    def will_write(self, *names: str) -> None:
        """Record top-level files the run is about to write (the index and
        summaries: :meth:`check` has made sure they are the report's, or
        ``force``)."""
        self.files |= set(names)
        self._write_manifest()

    def __exit__(self, kind, exc, tb):
        try:
            if exc is not None:
                for tmp, _ in self.staged:
                    shutil.rmtree(tmp, ignore_errors=True)
                    self.pending = [n for n in self.pending if n != tmp.name]
                try:
                    if not (self.files or self.pending or self._had_manifest):
                        self.manifest_path.unlink(missing_ok=True)  # a first run: leave nothing
                    else:
                        self._write_manifest()
                except OSError:
                    pass
                what = (
                    f"some scene folders were already replaced; {self.out / 'index.html'} is "
                    "the old index"
                    if self.swapping
                    else f"nothing was replaced: the report in {self.out} is as it was"
                )
                self.log(
                    f"report: stopped ({kind.__name__}{': ' + str(exc) if str(exc) else ''}); "
                    f"{what}"
                )
        finally:
            self._lock.release()
        return False


# The lock's file is the report's own too (a second run must see it).
assert LOCK_NAME != MANIFEST_NAME
