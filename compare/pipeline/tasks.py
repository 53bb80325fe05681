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

The last guard against non-finite results (:func:`check_finite`): every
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
import re
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from compare.analysis.comparison import SceneComparison, compare_scaled_scene
from compare.analysis.quality import Quality, resolve_quality, scaled_scene
from compare.analysis.sweep import sweep_row
from compare.render.cache import Cache, MemoryCache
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
            task.scene, task.quality, cache=cache, progress=progress, log=log
        )
    except ValueError as exc:
        found = _REFUSED_NONFINITE.search(str(exc))
        if found is None or isinstance(exc, NonFiniteResult):
            raise
        # a render the cache does not see (the Phong pass), refused by the metrics
        what = _METRIC_IMAGES.get(found[1], found[1])
        raise NonFiniteResult(
            "comparing", [(what, _many(int(found[2]), "pixel"))], likely_culprit(task.scene)
        ) from exc
    # the whole comparison here, where it is (a sweep hands back only its row)
    check_finite(comparison, task.scene, doing="comparing")
    value = comparison if task.keep == "comparison" else sweep_row(comparison, task.assignments)
    return TaskResult(value, getattr(cache, "recorded", {}))


# ----------------------------------------------------------------------------
# The last guard: no NaN or inf in a result
# ----------------------------------------------------------------------------


class NonFiniteResult(ValueError):
    """A render or metric came out NaN or inf: bad input (exit 2), since every
    scene that validates is meant to render finite (the bounds at parse time,
    :data:`compare.scene.schema.MAX_EMISSION`). ``parts``: [(what, count)],
    ``parts``: [(what, how many: "3 values", "1 pixel")], ``culprit``: the
    field most likely responsible, in words."""

    bad_input = True

    def __init__(self, doing: str, parts: Iterable[tuple[str, str]], culprit: str) -> None:
        self.doing = doing
        self.parts = list(parts)
        self.culprit = culprit
        listed = ", ".join(f"{what} ({count})" for what, count in self.parts[:3])
        more = f" and {len(self.parts) - 3} more" if len(self.parts) > 3 else ""
        super().__init__(
            f"{doing} gave NaN or inf values: {listed}{more}; nothing was written "
            f"or cached from it. The field most likely responsible: {culprit}"
        )

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:  # from a worker: rebuilt from its fields
        return NonFiniteResult, (self.doing, self.parts, self.culprit)


def _count(array: Any) -> int:
    """Non-finite values of a float array (0 for anything else)."""
    if array is None:
        return 0
    a = np.asarray(array)
    if a.dtype.kind not in "fc":
        return 0
    return int(a.size - np.count_nonzero(np.isfinite(a)))


def _render_parts(render: Any, name: str) -> Iterator[tuple[str, str]]:
    """(what, count) of every array of a Render that holds a non-finite value."""
    for what, array in (
        ("image", render.image),
        ("first moments", getattr(render, "m1_xyz", None)),
        ("second moments", getattr(render, "m2_xyz", None)),
        ("batch means", getattr(render, "batch_xyz", None)),
    ):
        count = _count(array)
        if count:
            yield f"{name} {what}", _many(count, "value")


def _many(count: int, noun: str) -> str:
    return f"{count} {noun}" + ("" if count == 1 else "s")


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
            parts += _render_parts(render, f"render {name}")
    elif isinstance(value, SceneComparison):
        for key, entry in value.images.items():
            if entry.same_as is None:  # a repeated rung is its original's render
                parts += _render_parts(entry.render, f"render {key}")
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
        parts += _render_parts(value, "render")
    return parts


def check_finite(value: Any, scene: Any, *, doing: str) -> None:
    """Raise :class:`NonFiniteResult` if ``value`` (see :func:`nonfinite_parts`)
    holds a NaN or inf, naming what held it and the field of ``scene`` most
    likely responsible; ``doing`` says what made it (``"rendering with phong"``)."""
    parts = nonfinite_parts(value)
    if parts:
        raise NonFiniteResult(doing, parts, likely_culprit(scene))


#: How the comparison's own checks (compare.analysis.metrics, compare.render.moments)
#: refuse an image with NaN or inf: the guard names that refusal as a non-finite result.
_REFUSED_NONFINITE = re.compile(r"(\w+) has non-finite values in (\d+) pixel")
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
