"""The report as tasks: every scene's comparison through the one loop, its page
written as it finishes, the pages swapped in together, the index last.

Atomicity and the user's files
------------------------------
A scene's folder is written in full into a hidden staging folder as its
task finishes; once every task has finished the staged folders are swapped
in together, then the summary files and, last, ``index.html`` are written.
A run stopped at any point before the swap (Ctrl-C, an error outside the
tasks) removes its staging folders and leaves the previous report as it
was. What the report may replace in its folder, and nothing else, is the
business of :class:`compare.pipeline.folder.ReportFolder`: its manifest,
the check before any rendering, the user's files carried over, a killed
run's leftovers, the lock.

A scene that fails, a file that does not validate or a comparison that
raises, fails alone: every other page is written and swapped in, then
:class:`~compare.pipeline.executors.TaskFailed` names the failed scenes.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from compare.pipeline.executors import TaskFailed
from compare.pipeline.folder import TOP_FILES, ReportFolder
from compare.pipeline.run import Plan, check_arguments, name_the_scene, plan_scenes, run_tasks
from compare.report.build import render_index, unique_slugs, write_scene_folder

__all__ = ["build_report"]


def build_report(
    scenes,
    *,
    out_dir="reports",
    quality="preview",
    cache=None,
    log=print,
    options=None,
    executor=None,
    shared_cache: bool = False,
    progress: bool = False,
    force: bool = False,
) -> Path:
    """Compare every scene and write the report; returns ``out_dir/index.html``.

    ``scenes``: scene files (TOML, Mitsuba XML, OBJ), all read and
    validated before any rendering, or a :class:`~compare.pipeline.Plan`
    of them already read by :func:`compare.pipeline.plan_scenes` (then
    ``quality`` and ``options`` are the plan's). ``quality``: a
    :data:`~compare.analysis.quality.QUALITIES` name or value. ``cache``: the
    client's :class:`compare.render.cache.Cache` for the references.
    ``executor``, ``shared_cache``: where the comparisons run
    (:func:`compare.pipeline.run_tasks`; default: this process).
    ``log(line)``: one line per scene and stage; the last line is the index
    page's path. ``progress``: progress bars on the renders.

    Nothing is swapped in before every scene has finished: Ctrl-C leaves
    the previous report in ``out_dir`` unchanged (module doc). A scene that
    fails fails alone: the others' pages are written, then TaskFailed. A
    file the report must write that exists and is not the report's is
    refused (:class:`~compare.pipeline.folder.ForeignFileError`, before any
    rendering where it can be seen then), unless ``force``; nothing else in
    ``out_dir`` is ever deleted or replaced.
    """
    check_arguments(quality=quality, cache=cache, log=log)
    if not isinstance(out_dir, (str, os.PathLike)):
        raise TypeError(f"out_dir: found {type(out_dir).__name__}, expected a folder's path")
    log = log or (lambda msg: None)
    t0 = time.perf_counter()
    if isinstance(scenes, Plan):
        plan = scenes
    else:
        paths = [scenes] if isinstance(scenes, (str, os.PathLike)) else list(scenes)
        plan = plan_scenes(paths, quality, options=options)
    if not plan.tasks and not plan.refused:
        raise ValueError("build_report needs at least one scene file")
    tasks = plan.tasks
    labels = [t.label for t in tasks]
    slugs = unique_slugs(labels)
    log(
        f"report: {len(tasks)} scene(s) as tasks"
        + (f"; {len(plan.refused)} refused before any rendering" if plan.refused else "")
    )
    results: dict = {}
    with ReportFolder(Path(out_dir), log, force=force) as folder:
        folder.check(slugs)

        def write_page(i, outcome):
            """As each task finishes: its page, staged."""
            if not outcome.ok:
                return
            c = outcome.value
            try:
                write_scene_folder(c, folder.stage(slugs[i]), index_href="../index.html", log=log)
            except Exception as exc:
                name_the_scene(exc, c.scene, "writing its page")
                raise
            results[i] = c

        outcomes = run_tasks(
            tasks,
            executor=executor,
            cache=cache,
            shared_cache=shared_cache,
            log=log,
            progress=progress,
            on_result=write_page,
        )
        done = sorted(results)
        folder.swap_all()
        folder.will_write(*TOP_FILES)
        index = render_index(
            [results[i] for i in done],
            folder.out,
            slugs=[slugs[i] for i in done],
            build_seconds=time.perf_counter() - t0,
        )
    log(f"report: {len(done)} scene(s) in {time.perf_counter() - t0:.1f} s")
    TaskFailed.check(outcomes, also=plan.refused)
    log(str(index.resolve()))
    return index
