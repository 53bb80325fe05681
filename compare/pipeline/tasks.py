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

The last guard against non-finite results (:func:`check_finite`, built on
:mod:`compare.render.finite`, which ``validate`` uses too): every
render a task makes is checked as it is stored (never into a cache, never
back to the client with NaN or inf in it), the comparison's renders and
metric values before its row is made, and again on the client as each
result comes back (:func:`compare.pipeline.run.run_tasks`); ``render`` checks
its render before writing it. One found raises :class:`NonFiniteResult`
(bad input: exit 2), naming what held it and the scene-file field most
likely responsible (:func:`compare.scene.model.likely_culprit`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from compare.analysis.comparison import SceneComparison, compare_scaled_scene
from compare.analysis.quality import Quality, resolve_quality, scaled_scene
from compare.analysis.sweep import sweep_row
from compare.arrays import NonFiniteImage
from compare.render.cache import Cache, MemoryCache
from compare.render.finite import (
    NonFiniteResult,
    nonfinite_image_result,
    render_parts,
)
from compare.render.ladder import ladder_keys
from compare.scene import Scene
from compare.scene.model import likely_culprit

__all__ = [
    "SceneTask",
    "TaskResult",
    "scene_task",
    "run_task",
    "KEEP",
    "NonFiniteResult",
    "nonfinite_parts",
    "check_finite",
]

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
    #: images rendered elsewhere, ((name, (H, W, 3) array), ...): external variants
    external: tuple[tuple[str, Any], ...] = ()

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
    cache: Cache | MemoryCache = _guarded(
        Cache(shared_cache) if shared_cache else MemoryCache(cached), task.scene
    )
    try:
        comparison = compare_scaled_scene(
            task.scene,
            task.quality,
            cache=cache,
            progress=progress,
            log=log,
            external=dict(task.external),
        )
    except NonFiniteImage as exc:
        # a render the cache does not see (the Phong pass), refused by the metrics
        raise nonfinite_image_result(
            exc, task.scene, doing="comparing", names=_METRIC_IMAGES
        ) from exc
    # the whole comparison here, where it is (a sweep hands back only its row)
    check_finite(comparison, task.scene, doing="comparing")
    value = comparison if task.keep == "comparison" else sweep_row(comparison, task.assignments)
    return TaskResult(value, getattr(cache, "recorded", {}))


# ----------------------------------------------------------------------------
# The last guard: no NaN or inf in a result
# ----------------------------------------------------------------------------


def _bad_metric(name: str, value: Any) -> bool:
    """A metric value that is not a number a comparison can report: NaN, or
    inf other than PSNR's +inf (identical images, MSE 0). Undefined metrics
    are None with a reason, never NaN."""
    if not isinstance(value, (float, np.floating)):
        return False
    return math.isnan(value) or (math.isinf(value) and not (name == "psnr" and value > 0))


def nonfinite_parts(value: Any) -> list[tuple[str, str]]:
    """[(what, count)] of the non-finite values in ``value``: a Render, a
    TaskResult (its value and every render it recorded), a SceneComparison
    (every render's image, moments and batch means; every metric's value)
    or a sweep row (its numbers); [] when all are finite."""
    parts: list[tuple[str, str]] = []
    if isinstance(value, TaskResult):
        parts += nonfinite_parts(value.value)
        for key, (render, extra) in value.recorded.items():
            name = (extra or {}).get("rung") or f"cached render {key[:12]}"
            parts += render_parts(render, f"render {name}")
    elif isinstance(value, SceneComparison):
        for key, entry in value.images.items():
            if entry.same_as is None:  # a repeated rung is its original's render
                parts += render_parts(entry.render, f"render {key}")
        for variant, metrics in value.metrics.items():
            for name, result in metrics.items():
                if _bad_metric(name, getattr(result, "value", None)):
                    parts.append((f"metric {name} of {variant}", repr(result.value)))
    elif isinstance(value, dict):  # a sweep row
        parts += [
            (f"sweep column {k}", repr(v))
            for k, v in value.items()
            if isinstance(v, (float, np.floating)) and not math.isfinite(v)
        ]
    elif hasattr(value, "image"):  # a Render
        parts += render_parts(value, "render")
    return parts


def check_finite(value: Any, scene: Any, *, doing: str) -> None:
    """Raise :class:`NonFiniteResult` if ``value`` (see :func:`nonfinite_parts`)
    holds a NaN or inf, naming what held it and the field of ``scene`` most
    likely responsible; ``doing`` says what made it (``"rendering with phong"``)."""
    parts = nonfinite_parts(value)
    if parts:
        raise NonFiniteResult(doing, parts, likely_culprit(scene))


#: The images the comparison's metrics compare, by the name their refusal gives them.
_METRIC_IMAGES = {"test": "a Phong variant's image", "reference": "the reference (R4)"}


def _guarded(cache: Any, scene: Any) -> Any:
    """``cache`` (a :class:`Cache` or :class:`MemoryCache`) refusing to store a
    render with NaN or inf values: each render is checked the moment it is
    made, before a shared cache writes it or the client gets it back. The
    instance's ``store`` is wrapped (its type stays the cache's own)."""
    store = cache.store

    def checked(key: str, render: Any, *, extra: dict[str, Any] | None = None) -> Any:
        name = (extra or {}).get("rung") or "a render"
        check_finite(render, scene, doing=f"rendering {name}")
        return store(key, render, extra=extra)

    cache.store = checked
    return cache
