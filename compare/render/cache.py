"""On-disk cache of path-traced references.

An entry is one EXR (image, XYZ moments, metadata, checksum) named by a
SHA-256 key over everything the render depends on: the scene file and its
meshes (``Scene.source_hash``), the render settings (rung, resolution, spp,
seed), and the Mitsuba, Dr.Jit and project versions and the variant. Writes
are atomic (:func:`compare.io.images.atomic_path`); an entry that fails to
read (truncated, corrupt: the EXR checksum catches flipped bytes) is deleted
and reported as a miss, so it is re-rendered, never used.

The folder is ``$LIGHTING_COMPARE_CACHE`` or ``.cache/lighting-compare``
under the working directory.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path

import numpy as np

from compare import __version__
from compare.io.images import ImageIOError, MOMENT_M1_LAYER, MOMENT_M2_LAYER, read_exr, write_exr
from compare.render.passes import Render

__all__ = ["Cache", "cache_key", "render_key", "default_cache_dir", "CACHE_ENV"]

CACHE_ENV = "LIGHTING_COMPARE_CACHE"


def default_cache_dir() -> Path:
    return Path(os.environ.get(CACHE_ENV, Path(".cache") / "lighting-compare"))


def cache_key(fields: dict) -> str:
    """SHA-256 of the JSON of ``fields`` (sorted keys) plus the versions in force."""
    from compare import backend

    import drjit
    import mitsuba

    payload = dict(fields)
    payload["_versions"] = {"lighting-compare": __version__, "mitsuba": mitsuba.__version__,
                            "drjit": drjit.__version__, "variant": backend.current().variant}
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def render_key(kind: str, scene, *, spp: int, seed: int, **fields) -> str:
    """The key of a render of ``scene``: its content hash, resolution, spp,
    seed, ``kind`` and whatever else ``fields`` name (modes, integrator)."""
    return cache_key({"kind": kind, "scene": scene.source_hash or repr(scene),
                      "width": scene.camera.width, "height": scene.camera.height,
                      "spp": spp, "seed": seed, **fields})


class Cache:
    """A folder of cached renders; ``enabled=False`` makes every lookup a miss
    and stores nothing (``--no-cache``)."""

    def __init__(self, folder=None, *, enabled: bool = True):
        self.folder = Path(folder) if folder is not None else default_cache_dir()
        self.enabled = enabled
        self.hits = 0
        self.misses = 0

    def path(self, key: str) -> Path:
        return self.folder / f"{key}.exr"

    def load(self, key: str) -> Render | None:
        """The cached render for ``key``, or None (missing, disabled, or corrupt)."""
        if not self.enabled:
            return None
        path = self.path(key)
        if not path.exists():
            self.misses += 1
            return None
        try:
            exr = read_exr(path)
            meta = exr.metadata
            render = Render(
                image=exr.image, spp=int(meta["spp"]), seed=int(meta["seed"]),
                seconds=float(meta["seconds"]), settings=dict(meta["settings"]),
                m1_xyz=exr.layers.get(MOMENT_M1_LAYER), m2_xyz=exr.layers.get(MOMENT_M2_LAYER))
        except (ImageIOError, KeyError, TypeError, ValueError) as exc:
            print(f"cache: entry {path.name} is unreadable ({exc}); re-rendering", file=sys.stderr)
            path.unlink(missing_ok=True)
            self.misses += 1
            return None
        self.hits += 1
        return render

    def store(self, key: str, render: Render, *, extra: dict | None = None) -> Path | None:
        if not self.enabled:
            return None
        self.folder.mkdir(parents=True, exist_ok=True)
        meta = {"spp": render.spp, "seed": render.seed, "seconds": render.seconds,
                "settings": render.settings, "cache_key": key}
        meta.update(extra or {})
        write_exr(self.path(key), render.image, layers=render.layers(), metadata=meta)
        return self.path(key)

    def clear(self) -> int:
        """Delete every entry; returns how many files were removed."""
        if not self.folder.is_dir():
            return 0
        count = 0
        for path in self.folder.glob("*.exr"):
            path.unlink(missing_ok=True)
            count += 1
        for path in self.folder.glob(".*.tmp-*"):  # leftovers of a killed process
            path.unlink(missing_ok=True)
        return count

    def get_or_render(self, key: str, render_fn, *, extra=None) -> tuple[Render, bool]:
        """(render, was_cached): the cached entry, or ``render_fn()`` stored under ``key``."""
        cached = self.load(key)
        if cached is not None:
            return cached, True
        render = render_fn()
        self.store(key, render, extra=extra)
        return render, False


def same_arrays(a: Render, b: Render) -> bool:
    """Bit-identical images and moments (used by tests of the cache)."""
    return (np.array_equal(a.image, b.image, equal_nan=True)
            and np.array_equal(a.m1_xyz, b.m1_xyz, equal_nan=True)
            and np.array_equal(a.m2_xyz, b.m2_xyz, equal_nan=True))
