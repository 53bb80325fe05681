"""A sweep as tasks: every point of the grid a comparison, run by the one loop."""

from __future__ import annotations

from pathlib import Path

from compare.analysis.quality import resolve_quality
from compare.analysis.sweep import (
    SweepResult,
    spec_list,
    point_label,
    point_scene_at,
    read_sweep_document,
    sweep_grid,
)
from compare.pipeline.executors import TaskFailed
from compare.pipeline.run import check_arguments, run_tasks
from compare.pipeline.tasks import scene_task

__all__ = ["run_sweep"]


def run_sweep(
    path,
    specs,
    *,
    quality="preview",
    cache=None,
    log=None,
    options=None,
    executor=None,
    shared_cache: bool = False,
) -> SweepResult:
    """Compare the scene file at ``path`` at every point of ``specs`` (one
    :class:`~compare.analysis.sweep.SweepSpec` or a sequence of one or two:
    a line or a grid, :func:`~compare.analysis.sweep.sweep_grid`).

    Every point's scene is made and validated first, on the client:
    SceneError for one the scene format refuses (the message names fields
    and values), before any rendering; ValueError for specs the grid
    refuses. The points then run as tasks (:func:`compare.pipeline.run_tasks`:
    ``executor``, ``cache``, ``shared_cache`` and ``log`` as there), each
    keeping only its row of numbers; a point that fails makes
    :class:`~compare.pipeline.executors.TaskFailed` name it, once every
    point has finished. The rows are in grid order (the first field
    slowest); a one-field sweep's rows start with ``value``.
    """
    check_arguments(quality=quality, cache=cache, log=log)  # at the door: before any file
    quality = resolve_quality(quality)
    specs = spec_list(specs)
    grid = sweep_grid(specs)
    path = Path(path)
    document = read_sweep_document(path, options)
    tasks = []
    for assignments in grid:  # every point validated before any is rendered
        scene = point_scene_at(document, path, assignments)
        tasks.append(
            scene_task(
                scene,
                quality,
                label=f"{scene.name}: {point_label(assignments)}",
                assignments=assignments,
                keep="row",
            )
        )
    outcomes = run_tasks(tasks, executor=executor, cache=cache, shared_cache=shared_cache, log=log)
    TaskFailed.check(outcomes)
    rows = [o.value for o in outcomes]
    if len(specs) == 1:
        rows = [{"value": row[specs[0].field], **row} for row in rows]
    return SweepResult(
        path.stem,
        specs[0].field,
        tuple(rows),
        tuple(s.field for s in specs),
        tuple(s.values for s in specs),
    )
