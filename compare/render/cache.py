"""On-disk cache of path-traced references.

An entry is one EXR (image, XYZ moments, metadata) named ``<key>.exr`` by a
SHA-256 key over everything the render depends on: the scene file and its
meshes (``Scene.source_hash``), the render settings (rung, resolution, spp,
seed), the Mitsuba, Dr.Jit and project versions and the variant, the
reference format (:data:`REFERENCE_FORMAT`) and a hash of the code that
makes references (:func:`code_hash`: the source of ``compare/render/*.py``,
``compare/shading/*.py`` and ``compare/scene/emitters.py``), so a change to
any of them is a miss, never a stale hit.

What the cache promises
-----------------------
- **Everything read back is checked.** The EXR's checksum
  (:mod:`compare.io.exr`, ``lc_digest``) covers the pixels, the moment
  layers and every metadata attribute (spp, seed, settings, ...); an entry
  without it, or failing it, is not used.
- **An entry is used only under its own key.** It records the key it was
  stored under (``lc.cache_key``) and the format (``lc.cache_format``); a
  valid file copied or renamed to another key's name is a miss.
- A miss of either kind deletes the entry, prints one line on stderr and
  the reference is rendered again. Writes are atomic
  (:func:`compare.io.atomic.atomic_path`).
- **Clearing removes only the cache's own entries**: a file named
  ``<64 hex digits>.exr`` whose header records that same key (and the
  cache's own leftover temporaries). Any other file in the folder, an
  ``.exr`` of the user's included, is left alone.
- **The location is checked before any work** (:meth:`Cache.check`): a
  cache path that is a file, or a folder where nothing can be written,
  fails with :class:`CacheError` (exit code 2, naming the path) before
  anything is rendered. :meth:`Cache.get_or_render` checks it too, before
  its first render.

The folder is ``$LIGHTING_COMPARE_CACHE`` or ``.cache/lighting-compare``
under the working directory.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import sys
from pathlib import Path

from compare.io.atomic import TEMP_PATTERN
from compare.io.images import (
    ImageIOError,
    MOMENT_M1_LAYER,
    MOMENT_M2_LAYER,
    batch_layers,
    read_exr,
    read_exr_metadata,
    write_exr,
)
from compare.io.paths import OutputPathError, check_writable_folder
from compare.provenance import versions
from compare.render.passes import Render

__all__ = [
    "MemoryCache",
    "Cache",
    "CacheError",
    "cache_key",
    "render_key",
    "default_cache_dir",
    "code_hash",
    "code_files",
    "CACHE_ENV",
    "REFERENCE_FORMAT",
    "resolve_cache",
]

CACHE_ENV = "LIGHTING_COMPARE_CACHE"

#: Version of what an entry holds and means. Bump it when a reference's
#: layout (layers, metadata) or meaning changes without a code change that
#: :func:`code_hash` sees.
REFERENCE_FORMAT = 3

_PACKAGE = Path(__file__).resolve().parent.parent
#: The code that makes references, relative to the package (globs).
CODE_GLOBS = ("render/*.py", "shading/*.py", "scene/emitters.py")
_KEY = re.compile(r"[0-9a-f]{64}")


class CacheError(OutputPathError):
    """The cache folder cannot be used (a file, or not writable): exit code 2."""


def default_cache_dir() -> Path:
    return Path(os.environ.get(CACHE_ENV, Path(".cache") / "lighting-compare"))


def code_files(package: Path = _PACKAGE) -> list[Path]:
    """The source files whose bytes :func:`code_hash` covers, sorted."""
    return sorted({p for pattern in CODE_GLOBS for p in package.glob(pattern) if p.is_file()})


def hash_files(paths, root: Path) -> str:
    """SHA-256 over each file's path relative to ``root`` and its bytes."""
    digest = hashlib.sha256()
    for path in paths:
        data = Path(path).read_bytes()
        name = Path(path).relative_to(root).as_posix().encode()
        digest.update(b"%d:%s%d:" % (len(name), name, len(data)))
        digest.update(data)
    return digest.hexdigest()


@functools.lru_cache(maxsize=1)
def code_hash() -> str:
    """Hash of the code that makes references (:func:`code_files`), once per process."""
    return hash_files(code_files(), _PACKAGE)


def cache_key(fields: dict) -> str:
    """SHA-256 of the JSON of ``fields`` (sorted keys) plus the versions in
    force, the reference format and the hash of the reference code."""
    payload = dict(fields)
    payload["_versions"] = versions()
    payload["_format"] = REFERENCE_FORMAT
    payload["_code"] = code_hash()
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def render_key(kind: str, scene, *, spp: int, seed: int, **fields) -> str:
    """The key of a render of ``scene``: its content hash, resolution, spp,
    seed, ``kind`` and whatever else ``fields`` name (modes, integrator)."""
    return cache_key(
        {
            "kind": kind,
            "scene": scene.source_hash or repr(scene),
            "width": scene.camera.width,
            "height": scene.camera.height,
            "spp": spp,
            "seed": seed,
            **fields,
        }
    )


def _one_line(text) -> str:
    return " ".join(str(text).split())


class _NotUsable(ValueError):
    """An entry that reads but must not be used (its key, format or checksum)."""


class Cache:
    """A folder of cached renders; ``enabled=False`` makes every lookup a miss
    and stores nothing (``--no-cache``)."""

    def __init__(self, folder=None, *, enabled: bool = True):
        self.folder = Path(folder) if folder is not None else default_cache_dir()
        self.enabled = enabled
        self.hits = 0
        self.misses = 0
        self._checked = False

    # -- location

    def check(self, *, write: bool = True) -> "Cache":
        """Raise :class:`CacheError` (naming the folder) unless the cache can be
        used: the path is a folder, or can be made one, and (``write``) files
        can be created in it. Creates nothing. A disabled cache is not checked.
        Returns the cache, so ``Cache().check()`` can be passed on."""
        if not self.enabled:
            return self
        try:
            if write:
                check_writable_folder(self.folder)
            elif self.folder.exists() and not self.folder.is_dir():
                raise OutputPathError(self.folder, "is a file, not a folder")
        except OutputPathError as e:
            raise CacheError(
                self.folder,
                f"{e.reason}; set ${CACHE_ENV} to a folder, or use --no-cache",
                what="cache folder",
            ) from None
        self._checked = self._checked or write
        return self

    def path(self, key: str) -> Path:
        if not isinstance(key, str) or not _KEY.fullmatch(key):
            raise ValueError(f"a cache key is 64 lower-case hex digits (cache_key()), not {key!r}")
        return self.folder / f"{key}.exr"

    # -- entries

    def load(self, key: str) -> Render | None:
        """The cached render for ``key``, or None (missing, disabled, corrupt,
        stored under another key or format: then deleted, one line on stderr)."""
        if not self.enabled:
            return None
        path = self.path(key)
        if not path.is_file():
            self.misses += 1
            return None
        try:
            exr = read_exr(path)
            meta = exr.metadata
            if exr.verified != "all":
                raise _NotUsable("it carries no checksum over its metadata (an older format)")
            if meta.get("cache_key") != key:
                raise _NotUsable(
                    f"it records the key {str(meta.get('cache_key'))[:12]}..., "
                    f"not {key[:12]}... (copied or renamed)"
                )
            if meta.get("cache_format") != REFERENCE_FORMAT:
                raise _NotUsable(
                    f"format {meta.get('cache_format')!r}, expected {REFERENCE_FORMAT}"
                )
            render = Render(
                image=exr.image,
                spp=int(meta["spp"]),
                seed=int(meta["seed"]),
                seconds=float(meta["seconds"]),
                settings=dict(meta["settings"]),
                m1_xyz=exr.layers.get(MOMENT_M1_LAYER),
                m2_xyz=exr.layers.get(MOMENT_M2_LAYER),
                batch_xyz=batch_layers(exr.layers),
            )
        except _NotUsable as exc:
            self._discard(path, f"is not used: {exc}")
            return None
        except (ImageIOError, KeyError, TypeError, ValueError) as exc:
            reason = exc.reason if isinstance(exc, ImageIOError) else f"{type(exc).__name__}: {exc}"
            self._discard(path, f"is unreadable ({reason})")
            return None
        self.hits += 1
        return render

    def _discard(self, path: Path, why: str) -> None:
        print(f"cache: entry {path.name} {_one_line(why)}; re-rendering", file=sys.stderr)
        try:
            path.unlink(missing_ok=True)
        except OSError:
            pass
        self.misses += 1

    def store(self, key: str, render: Render, *, extra: dict | None = None) -> Path | None:
        """Store ``render`` under ``key``; returns the entry's path, or None when
        disabled or when the entry cannot be written (one line on stderr: the
        render itself is fine, only the caching failed)."""
        if not self.enabled:
            return None
        path = self.path(key)
        meta = dict(extra or {})
        meta.update(
            {
                "spp": render.spp,
                "seed": render.seed,
                "seconds": render.seconds,
                "settings": render.settings,
                "cache_key": key,
                "cache_format": REFERENCE_FORMAT,
            }
        )
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            write_exr(path, render.image, layers=render.layers(), metadata=meta)
        except OSError as exc:
            print(
                f"cache: cannot store {path} ({_one_line(exc)}); continuing without it",
                file=sys.stderr,
            )
            return None
        except ImageIOError as exc:
            if exc.reason.startswith("cannot be written"):
                print(
                    f"cache: cannot store {path} ({_one_line(exc.reason)}); continuing without it",
                    file=sys.stderr,
                )
                return None
            raise
        return path

    def entries(self) -> list[Path]:
        """The cache's own entries: files ``<key>.exr`` whose header records ``key``."""
        if not self.folder.is_dir():
            return []
        found = []
        for path in sorted(self.folder.iterdir()):
            if (
                not (path.suffix == ".exr" and _KEY.fullmatch(path.stem))
                or path.is_symlink()
                or not path.is_file()
            ):
                continue
            try:
                if read_exr_metadata(path).get("cache_key") == path.stem:
                    found.append(path)
            except ImageIOError:
                continue
        return found

    def _leftovers(self) -> list[Path]:
        """Temporary files of this cache's writes that a killed process left."""
        out = []
        for path in self.folder.glob(".*.tmp-*"):
            m = TEMP_PATTERN.match(path.name)
            if m and _KEY.fullmatch(m.group(1)) and m.group(2) == ".exr" and path.is_file():
                out.append(path)
        return out

    def clear(self) -> int:
        """Delete the cache's own entries (:meth:`entries`) and its leftover
        temporaries; returns how many entries were removed. Nothing else in
        the folder is touched."""
        if not self.folder.is_dir():
            return 0
        count = 0
        for path in self.entries():
            path.unlink(missing_ok=True)
            count += 1
        for path in self._leftovers():
            path.unlink(missing_ok=True)
        return count

    def get_or_render(self, key: str, render_fn, *, extra=None) -> tuple[Render, bool]:
        """(render, was_cached): the cached entry, or ``render_fn()`` stored under
        ``key``. Before the first render the location is checked
        (:meth:`check`), so a bad cache path fails before any work."""
        cached = self.load(key)
        if cached is not None:
            return cached, True
        if self.enabled and not self._checked:
            self.check()
        render = render_fn()
        self.store(key, render, extra=extra)
        return render, False


class MemoryCache:
    """A cache in memory with :class:`Cache`'s interface, for a worker process
    that has no disk of its own (:mod:`compare.pipeline.tasks`): ``entries``
    ({key: Render}, what the client's cache held for this task) answer
    lookups; every render made instead is kept in :attr:`recorded` ({key:
    (render, extra)}) for the client to store."""

    def __init__(self, entries: dict | None = None):
        self.entries_given = dict(entries or {})
        self.recorded: dict = {}
        self.enabled = True
        self.hits = 0
        self.misses = 0

    def check(self, *, write: bool = True) -> "MemoryCache":
        return self

    def load(self, key: str):
        found = self.entries_given.get(key)
        if found is None:
            self.misses += 1
        else:
            self.hits += 1
        return found

    def store(self, key: str, render: Render, *, extra: dict | None = None):
        self.recorded[key] = (render, dict(extra or {}))
        return None

    def get_or_render(self, key: str, render_fn, *, extra=None) -> tuple[Render, bool]:
        cached = self.load(key)
        if cached is not None:
            return cached, True
        render = render_fn()
        self.store(key, render, extra=extra)
        return render, False


def resolve_cache(cache) -> "Cache | MemoryCache":
    """The cache a comparison uses: ``None`` is the project's cache folder
    (:class:`Cache`), a :class:`Cache` or :class:`MemoryCache` is taken as it
    is; anything else is a TypeError naming what was found (checked at the
    door of the API, before any work)."""
    if cache is None:
        return Cache()
    if isinstance(cache, (Cache, MemoryCache)):
        return cache
    raise TypeError(
        f"cache: found {cache!r} ({type(cache).__name__}), expected a "
        "compare.render.cache.Cache (e.g. Cache(folder) or Cache(enabled=False)) "
        "or None for the project's cache folder"
    )
