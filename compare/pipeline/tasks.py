"""Tasks: one comparison each, planned on the client, run by any executor.

A :class:`SceneTask` is a value: the scene, read, validated and scaled to
its quality once on the client, the resolved :class:`Quality`, the seed (the
scene's ``render.seed``), and for a sweep point the fields it sets. It
pickles, so the same task runs in this process or on a Dask worker; what a
task returns (:class:`TaskResult`) is a value too: the comparison, or for a
sweep only its row of numbers, and the renders it made that the client's
cache lacked.

The cache never travels: :func:`run_task` gets the renders the client found
(``cached``, a dict) or the folder of a cache every worker sees
(``shared_cache``), and hands back what it rendered (``recorded``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from compare.analysis.comparison import SceneComparison, compare_scaled_scene
from compare.analysis.quality import Quality, resolve_quality, scaled_scene
from compare.analysis.sweep import sweep_row
from compare.render.cache import Cache, MemoryCache
from compare.render.ladder import ladder_keys
from compare.scene import Scene

__all__ = ["SceneTask", "TaskResult", "scene_task", "run_task", "KEEP"]

#: What a task hands back: the whole comparison (``compare``, the report) or
#: its row of numbers (a sweep keeps no images: a point is a few hundred bytes).
KEEP = ("comparison", "row")


@dataclass(frozen=True)
class SceneTask:
    """One comparison to run (see the module doc).

    ``label``: the task's name in progress lines and errors; ``scene``: at
    the resolution and spp of ``quality`` already; ``assignments``: a sweep
    point's ``((field, value), ...)``, ``()`` otherwise; ``keep``: one of
    :data:`KEEP`."""

    label: str
    scene: Scene
    quality: Quality
    assignments: tuple[tuple[str, float], ...] = ()
    keep: str = "comparison"

    def __post_init__(self) -> None:
        if self.keep not in KEEP:
            raise ValueError(f"SceneTask.keep: found {self.keep!r}, expected one of {KEEP}")

    @property
    def seed(self) -> int:
        return int(self.scene.render.seed)

    @property
    def work(self) -> int:
        """Pixels times spp: the order of the tasks' cost, to submit the biggest first."""
        cam = self.scene.camera
        return int(cam.width * cam.height * self.scene.render.spp)

    def cache_keys(self) -> list[str]:
        """The cache keys of the rungs this task renders (not those that repeat a rung)."""
        return list(ladder_keys(self.scene).values())


def scene_task(
    scene: Scene,
    quality: str | Quality,
    *,
    label: str | None = None,
    assignments: tuple[tuple[str, float], ...] = (),
    keep: str = "comparison",
) -> SceneTask:
    """The task of a validated ``scene`` at ``quality`` (a name or a value):
    the one place a scene is scaled for the pipeline."""
    q = resolve_quality(quality)
    return SceneTask(label or scene.name, scaled_scene(scene, q), q, tuple(assignments), keep)


@dataclass
class TaskResult:
    """What :func:`run_task` returns: ``value`` (a
    :class:`~compare.analysis.comparison.SceneComparison`, or a sweep row)
    and ``recorded``, {cache key: (Render, extra)} of the renders made."""

    value: SceneComparison | dict[str, Any]
    recorded: dict[str, Any] = field(default_factory=dict)


def run_task(
    *,
    task: SceneTask,
    cached: dict[str, Any] | None = None,
    shared_cache: str | None = None,
    log: Callable[[str], None] | None = None,
    progress: bool = False,
) -> TaskResult:
    """Run one task, in any process. ``cached``: {cache key: Render} the
    client found; ``shared_cache``: a cache folder this process reads and
    fills itself (then ``cached`` is unused and nothing is recorded).
    ``log`` / ``progress``: only where the task runs in the client's process."""
    cache: Cache | MemoryCache = Cache(shared_cache) if shared_cache else MemoryCache(cached)
    comparison = compare_scaled_scene(
        task.scene, task.quality, cache=cache, progress=progress, log=log
    )
    value = comparison if task.keep == "comparison" else sweep_row(comparison, task.assignments)
    return TaskResult(value, getattr(cache, "recorded", {}))
