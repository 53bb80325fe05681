"""The one loop: tasks through an executor, the cache on the client.

:func:`run_tasks` is the road every command takes (``compare``, ``sweep``,
``report``), whatever runs the tasks: it looks each task's rungs up in the
client's cache as the task is handed out, maps :func:`~compare.pipeline.tasks.run_task`
over the tasks on the executor (the biggest first), stores what each task
rendered in the client's cache as it finishes, and hands each
:class:`~compare.pipeline.executors.Outcome` (its ``value`` the comparison
or the sweep row) to the caller. :func:`plan_scenes` reads the scene files
once, on the client, for it; :func:`compare_scenes` is the ``compare``
command's use of both.

Every result passes the last guard here as it comes back
(:func:`~compare.pipeline.tasks.check_finite`): a task whose renders or
metrics hold NaN or inf fails alone with
:class:`~compare.pipeline.tasks.NonFiniteResult` (exit 2, naming the field
most likely responsible), and nothing of it is cached or handed on (no page,
no row).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from compare.analysis.comparison import check_log
from compare.analysis.quality import resolve_quality
from compare.pipeline.executors import Outcome, SerialExecutor, TaskFailed
from compare.pipeline.tasks import (
    NonFiniteResult,
    SceneTask,
    TaskResult,
    check_finite,
    run_task,
    scene_task,
)
from compare.render.cache import resolve_cache
from compare.scene import SceneError, load_scene

__all__ = [
    "Plan",
    "plan_scenes",
    "run_tasks",
    "compare_scenes",
    "name_the_scene",
    "check_arguments",
]


def name_the_scene(exc: BaseException, scene, doing: str) -> None:
    """Make ``exc`` name the scene it failed on, keeping its type (and so the
    command line's exit code):
    ``scene 'dark' (scenes/dark.toml) failed while comparing: <message>``.

    The message is prefixed where it is the exception's first argument (every
    exception whose text comes from its arguments); the same words are also
    added as a note, which tracebacks show for any exception.
    """
    where = f"scene {scene.name!r} ({scene.path or 'not from a file'}) failed while {doing}"
    exc.add_note(where)
    if (
        type(exc).__str__ is BaseException.__str__
        and exc.args
        and isinstance(exc.args[0], str)
        and not exc.args[0].startswith("scene ")
    ):
        exc.args = (f"{where}: {exc.args[0]}",) + exc.args[1:]


@dataclass
class Plan:
    """Scene files read for the pipeline: one task per scene that validated,
    and ``refused``, [(path, SceneError)] for the files that did not (each
    fails alone: the others still run)."""

    tasks: list[SceneTask]
    refused: list = field(default_factory=list)

    @property
    def scenes(self) -> list:
        """The tasks' scenes, scaled to the plan's quality."""
        return [t.scene for t in self.tasks]

    def warnings(self) -> list[str]:
        """``PATH: warning: TEXT`` for every scene's warnings (an import's approximations)."""
        return [
            f"{t.scene.path or t.label}: warning: {w}" for t in self.tasks for w in t.scene.warnings
        ]


def check_arguments(*, quality, cache=None, log=None) -> None:
    """The pipeline's door: ``quality`` a preset's name or value, ``cache`` a
    Cache or None, ``log`` a callable or None; ValueError / TypeError with
    the command line's words otherwise, before any file is read."""
    resolve_quality(quality)
    resolve_cache(cache)
    check_log(log)


def plan_scenes(paths, quality, *, options=None, refuse_alone: bool = True) -> Plan:
    """Read and validate every scene file of ``paths`` once, before any work,
    and make its task at ``quality``. ``refuse_alone``: a file that fails
    validation goes into :attr:`Plan.refused` (the report: the others still
    run); False: its SceneError is raised at once (``compare``: nothing runs)."""
    quality = resolve_quality(quality)  # at the door: before any file is read
    tasks, refused = [], []
    for path in paths:
        try:
            scene = load_scene(path, options)
        except SceneError as exc:
            if not refuse_alone:
                raise
            refused.append((str(path), exc))
            continue
        tasks.append(scene_task(scene, quality))
    return Plan(tasks, refused)


def run_tasks(
    tasks: list[SceneTask],
    *,
    executor=None,
    cache=None,
    shared_cache: bool = False,
    log=None,
    progress: bool = False,
    on_result=None,
) -> list[Outcome]:
    """Run ``tasks`` on ``executor`` (default :class:`SerialExecutor`) and
    return one Outcome per task, in input order, its ``value`` the task's
    comparison or row (:attr:`TaskResult.value`); a task that raised has its
    ``error`` instead (it fails alone). ``cache``: the client's
    :class:`~compare.render.cache.Cache` (default: the project's cache
    folder, as for :func:`~compare.analysis.comparison.compare_scene`), looked up as
    each task is handed out and filled as each finishes, so that no worker
    needs a disk; ``shared_cache``: the workers read and fill ``cache``'s
    folder themselves (one every worker sees). ``log(line)``: progress lines
    (in this process, a task's own lines, prefixed ``[i/n]``, with the time
    left; on a cluster, the executor's). ``progress``: progress bars of the
    renders (in this process only). ``on_result(i, outcome)``: as each task
    finishes (the report writes its page then).
    """
    executor = SerialExecutor() if executor is None else executor
    cache = resolve_cache(cache)
    say = log or (lambda msg: None)
    shared = str(cache.folder) if shared_cache and cache.enabled else None
    local = bool(getattr(executor, "in_process", False))
    n = len(tasks)
    done = {"work": 0, "seconds": 0.0, "count": 0}
    started: dict[int, float] = {}

    def time_left(remaining_work: int) -> str:
        if not done["work"]:
            return "time left: unknown until a scene has finished"
        left = done["seconds"] / done["work"] * remaining_work
        return f"about {left:.0f} s left (estimated from {done['count']} finished scene(s))"

    def prepare(i: int, kwargs: dict) -> dict:
        task = tasks[i]
        if local:
            cam = task.scene.camera
            say(
                f"[{i + 1}/{n}] {task.label}: {cam.width}x{cam.height}, {task.scene.render.spp} "
                f"spp, quality {task.quality.name}; {time_left(sum(t.work for t in tasks[i:]))}"
            )
            started[i] = time.perf_counter()
        if shared is not None:
            return kwargs
        found = {
            key: render for key in task.cache_keys() if (render := cache.load(key)) is not None
        }
        return {**kwargs, "cached": found}

    def finished(i: int, outcome: Outcome) -> None:
        if outcome.ok:
            result: TaskResult = outcome.value
            try:  # the last guard, on the client: nothing non-finite is cached or kept
                check_finite(result, tasks[i].scene, doing="comparing")
            except NonFiniteResult as exc:
                outcome.value, outcome.error = None, exc
        if outcome.ok:
            for key, (render, extra) in result.recorded.items():
                cache.store(key, render, extra=extra)
            outcome.value = result.value
        else:
            name_the_scene(outcome.error, tasks[i].scene, "comparing")
        if local and i in started:
            seconds = time.perf_counter() - started[i]
            done["work"] += tasks[i].work
            done["seconds"] += seconds
            done["count"] += 1
            rest = sum(t.work for t in tasks[i + 1 :])
            state = "done" if outcome.ok else "failed"
            say(
                f"[{i + 1}/{n}] {tasks[i].label}: {state} in {seconds:.1f} s"
                + (f"; {time_left(rest)}" if i + 1 < n else "")
            )
        if on_result is not None:
            on_result(i, outcome)

    def task_log(i: int):
        return lambda msg: say(f"[{i + 1}/{n}] {msg}")

    items = [
        {
            "task": t,
            "shared_cache": shared,
            "log": task_log(i) if local and log else None,
            "progress": progress and local,
        }
        for i, t in enumerate(tasks)
    ]
    order = sorted(range(n), key=lambda i: -tasks[i].work)
    return executor.map(
        run_task,
        items,
        [t.label for t in tasks],
        log=log,
        on_result=finished,
        order=order,
        prepare=prepare,
    )


def compare_scenes(
    scenes,
    *,
    quality="preview",
    cache=None,
    options=None,
    executor=None,
    shared_cache: bool = False,
    log=None,
) -> list:
    """The comparison of every scene, in their order (the ``compare``
    command). ``scenes``: scene file paths, read here (a bad file refuses
    the run before any work: SceneError), or a :class:`Plan` already made
    by :func:`plan_scenes` (the command line reads the files once, for its
    memory estimate too; ``quality`` and ``options`` are then the plan's).
    A comparison that fails makes :class:`TaskFailed` name it, once the
    others have finished."""
    plan = (
        scenes
        if isinstance(scenes, Plan)
        else plan_scenes([Path(p) for p in scenes], quality, options=options, refuse_alone=False)
    )
    outcomes = run_tasks(
        plan.tasks, executor=executor, cache=cache, shared_cache=shared_cache, log=log
    )
    TaskFailed.check(outcomes)
    return [o.value for o in outcomes]
