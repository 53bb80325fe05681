"""The one road from scene files to results: tasks on an executor, the cache on the client.

Every command that compares, ``compare``, ``sweep`` and ``report``, goes the
same way, whatever runs the work:

1. :func:`plan_scenes` (or, for a sweep, each point's scene) reads and
   validates the scene files once, on the client, and makes one
   :class:`~compare.pipeline.tasks.SceneTask` per scene: the scene scaled
   to its resolved :class:`~compare.analysis.quality.Quality` once, its
   seed, a sweep point's fields.
2. :func:`run_tasks` hands the tasks to an executor
   (:mod:`compare.pipeline.executors`: this process by default, or a Dask
   cluster), looking up each task's rungs in the client's cache as it goes
   out and storing what it rendered as it comes back. A task that fails
   fails alone.
3. The caller keeps the values: :func:`compare_scenes` the comparisons,
   :func:`run_sweep` a row of numbers per point, :func:`build_report` a page
   per scene (written as each finishes, swapped in together, then the index).

The serial run and the cluster run share every line after the choice of
executor; the results are the same, bit for bit.
"""

from __future__ import annotations

import compare.report.notebook  # noqa: F401 - registers the results' notebook display
from compare.pipeline.executors import (
    ClusterUnavailable,
    DaskExecutor,
    Outcome,
    SerialExecutor,
    TaskFailed,
    open_executor,
)
from compare.pipeline.report import build_report
from compare.pipeline.run import Plan, compare_scenes, plan_scenes, run_tasks
from compare.pipeline.sweep import run_sweep
from compare.pipeline.tasks import SceneTask, TaskResult, run_task, scene_task

__all__ = [
    "plan_scenes",
    "Plan",
    "run_tasks",
    "compare_scenes",
    "run_sweep",
    "build_report",
    "SceneTask",
    "TaskResult",
    "scene_task",
    "run_task",
    "Outcome",
    "SerialExecutor",
    "DaskExecutor",
    "open_executor",
    "TaskFailed",
    "ClusterUnavailable",
]
