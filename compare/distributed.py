"""Independent work on a Dask cluster, or in this process (the default).

The harness's independent units of work are *tasks*: plain functions of
plain inputs (the scene as data, the settings, the seed) with plain outputs
(arrays, tables, a :class:`~compare.analysis.comparison.SceneComparison`),
so that they can travel to another process:

- :func:`compare_task`: the comparison of one scene (the report, ``compare``);
- a sweep point (:func:`compare.analysis.sweep.sweep_point`);
- one rung of one scene (:func:`rung_task`), for work finer than a scene
  (the report and ``compare`` send whole scenes: a scene's rungs share its
  compiles and JIT kernels, so one task per scene does the least work).

An *executor* maps a task over a list of keyword dicts and returns one
:class:`Outcome` per item, in input order, whatever order they finished in,
so that a cluster run gives the same numbers, bit for bit, as a serial run
with the same seeds (every render is a deterministic function of its scene,
spp and seed):

``SerialExecutor``
    today's path: each task in this process, one after the other.
``DaskExecutor``
    a ``distributed.Client``: ``--workers N`` starts a ``LocalCluster`` of N
    worker processes (one thread each; each process's Dr.Jit thread pool gets
    its share of the cores, its Mitsuba variant and libLLVM set by
    :class:`WorkerSetup` as it starts, restarted workers included);
    ``--scheduler ADDRESS`` joins an existing cluster. A worker that dies
    mid-task (killed, out of memory) has its task run again on another
    worker, by the scheduler, up to ``distributed.scheduler.allowed-failures``
    times (Dask's default 3); each such loss is logged. A task that raises
    fails alone: its :class:`Outcome` carries the error, the other tasks
    finish. Ctrl-C cancels every task of the cluster and closes the client.
    One progress bar over the tasks names the ones in flight and estimates
    the time left; the dashboard's address is printed when there is one.

The reference cache stays with the client: before submitting a scene the
client looks up the scene's rungs (:func:`compare.render.ladder.ladder_keys`)
in its :class:`~compare.render.cache.Cache` and sends what it found; the
worker renders the rest into a :class:`~compare.render.cache.MemoryCache`
and returns those renders, which the client stores. Workers need no disk.
With a shared cache folder (``--shared-cache``: one every worker can read
and write, e.g. on a network file system) the workers use it directly.

``dask`` and ``distributed`` are an optional extra
(``pip install lighting-compare[cluster]``); :func:`open_executor` says so
when a flag needs them and they are missing.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
from dataclasses import dataclass

__all__ = ["Outcome", "SerialExecutor", "DaskExecutor", "open_executor", "compare_task", "rung_task",
           "task_item", "store_recorded",
           "ClusterUnavailable", "WorkerSetup", "TaskFailed"]


class ClusterUnavailable(RuntimeError):
    """``--workers`` / ``--scheduler`` without dask + distributed installed, or no cluster there."""


class TaskFailed(RuntimeError):
    """Some tasks failed; ``failures`` is [(label, exception)] (the others finished)."""

    def __init__(self, failures):
        self.failures = list(failures)
        lines = [f"{label}: {type(exc).__name__}: {exc}" for label, exc in self.failures]
        super().__init__("; ".join(lines))


@dataclass
class Outcome:
    """One task's result: ``value`` or ``error`` (the exception it raised)."""

    label: str
    value: object = None
    error: BaseException | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


# ----------------------------------------------------------------------------
# Tasks
# ----------------------------------------------------------------------------

def compare_task(*, document: dict, path: str, meshes: dict, origin, quality: str,
                 cached: dict, shared_cache: str | None = None) -> dict:
    """The comparison of one scene, on any process: ``document`` / ``meshes``
    / ``origin`` (a :class:`~compare.scene.load.SceneDocument`'s parts: the
    scene as data, validated here, so that a bad scene fails in its own
    task), ``quality`` a quality name, ``cached`` {cache key: Render} from the
    client's cache; ``shared_cache``: a cache folder every worker sees (then
    the worker reads and fills it itself, and ``cached`` is empty). Returns
    {"comparison": SceneComparison, "recorded": {key: (Render, extra)}} (the
    renders the client's cache lacks; empty with a shared cache)."""
    from compare.analysis.comparison import compare_scene
    from compare.render.cache import Cache, MemoryCache
    from compare.scene.load import SceneDocument

    scene = SceneDocument(path, document, meshes, origin).parse()
    cache = Cache(shared_cache) if shared_cache else MemoryCache(cached)
    comparison = compare_scene(scene, quality=quality, cache=cache)
    return {"comparison": comparison, "recorded": getattr(cache, "recorded", {})}


def task_item(document, scene, quality, cache, *, shared_cache: bool = False) -> dict:
    """The keyword arguments of :func:`compare_task` for a scene read by the
    client (``document``, a :class:`~compare.scene.load.SceneDocument`, and its
    validated ``scene``): the scene as data and, unless the workers share
    ``cache``'s folder, the renders of its rungs the client's cache holds."""
    from compare.analysis.quality import scaled_scene
    from compare.render.ladder import ladder_keys

    shared = str(cache.folder) if shared_cache and cache.enabled else None
    cached = {}
    if shared is None:
        keys = ladder_keys(scaled_scene(scene, quality))
        cached = {k: r for k, r in ((k, cache.load(k)) for k in keys.values()) if r is not None}
    return {"document": document.data, "path": str(document.path), "meshes": document.meshes,
            "origin": document.imported, "quality": quality.name, "cached": cached,
            "shared_cache": shared}


def store_recorded(cache, result: dict) -> None:
    """Store in the client's ``cache`` the renders a task made (its ``recorded``)."""
    for key, (render, extra) in result["recorded"].items():
        cache.store(key, render, extra=extra)


def rung_task(*, document: dict, path: str, meshes: dict, origin, rung: str, quality: str,
              cached: dict | None = None) -> dict:
    """One rung (``"R0"`` .. ``"R4"``) of one scene at ``quality``, on any
    process: {"render": Render, "recorded": {key: (Render, extra)}}; ``cached``
    as for :func:`compare_task`."""
    from compare.analysis.quality import QUALITIES, scaled_scene
    from compare.render.cache import MemoryCache
    from compare.render.ladder import render_ladder
    from compare.scene.load import SceneDocument

    scene = scaled_scene(SceneDocument(path, document, meshes, origin).parse(), QUALITIES[quality])
    cache = MemoryCache(cached)
    ladder = render_ladder(scene, rungs=(rung,), cache=cache)
    return {"render": ladder.renders[rung], "recorded": cache.recorded}


# ----------------------------------------------------------------------------
# Executors
# ----------------------------------------------------------------------------

class SerialExecutor:
    """Each task in this process, in order (the default: today's path)."""

    dashboard = None

    def map(self, fn, items: list[dict], labels: list[str], *, log=None, on_result=None,
            order=None) -> list[Outcome]:
        """``on_result(i, outcome)`` as each task finishes; ``order``: ignored
        here (the tasks run in input order)."""
        out = []
        for i, (kwargs, label) in enumerate(zip(items, labels)):
            try:
                outcome = Outcome(label, fn(**kwargs))
            except Exception as exc:  # noqa: BLE001 - the caller reports each task's failure
                outcome = Outcome(label, error=exc)
            out.append(outcome)
            if on_result is not None:
                on_result(i, outcome)
        return out


try:  # the optional extra: WorkerSetup is a real WorkerPlugin where distributed is installed
    from distributed.diagnostics.plugin import WorkerPlugin as _PluginBase
except ImportError:  # pragma: no cover - without the extra nothing registers it
    _PluginBase = object


class WorkerSetup(_PluginBase):
    """Runs in every Dask worker as it starts (restarted ones too): the
    project's Mitsuba variant and libLLVM (:func:`compare.backend.mitsuba`),
    Dr.Jit's thread pool sized ``threads``."""

    name = "lighting-compare-setup"

    def __init__(self, threads: int | None):
        self.threads = threads

    def setup(self, worker=None):
        from compare import backend

        backend.mitsuba()
        if self.threads:
            import drjit as dr

            dr.set_thread_count(int(self.threads))


class _WorkerWatch:
    """Logs every worker that leaves the cluster while tasks run (killed, out
    of memory): the scheduler runs its tasks again on another worker. Polls
    the scheduler's worker list every ``period`` seconds in a thread."""

    def __init__(self, client, log, period: float = 0.5):
        import threading

        self.client, self.log, self.period = client, log, period
        self._stop = threading.Event()
        self._known = set(self._workers())
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _workers(self):
        try:
            return self.client.scheduler_info().get("workers", {}).keys()
        except Exception:  # noqa: BLE001 - a scheduler busy or gone: try again later
            return self._known

    def _run(self):
        while not self._stop.wait(self.period):
            now = set(self._workers())
            for gone in sorted(self._known - now):
                self.log(f"cluster: worker {gone} left while tasks were running (killed or out of "
                         "memory); the scheduler runs its tasks again on another worker")
            self._known = now | self._known if not (self._known - now) else now

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=2 * self.period)


class DaskExecutor:
    """Tasks on a ``distributed.Client`` (see the module docstring)."""

    def __init__(self, client, *, progress: bool = True):
        self.client = client
        self.progress = progress
        self.dashboard = getattr(client, "dashboard_link", None)

    def map(self, fn, items: list[dict], labels: list[str], *, log=None, on_result=None,
            order=None) -> list[Outcome]:
        """Submit every task (in ``order``, a permutation of the indices, e.g.
        the biggest first so that the last one to start is a small one; the
        results keep the input order); ``on_result(i, outcome)`` in this
        process as each one finishes."""
        from distributed import as_completed

        log = log or (lambda msg: None)
        watch = _WorkerWatch(self.client, log).__enter__()
        order = list(order) if order is not None else list(range(len(items)))
        submitted = {i: self.client.submit(fn, **items[i],
                                           key=f"{labels[i]}-{i}-{os.getpid()}-{time.time_ns()}",
                                           pure=False)
                     for i in order}
        futures = [submitted[i] for i in range(len(items))]
        index = {f.key: i for i, f in enumerate(futures)}
        outcomes: list[Outcome | None] = [None] * len(futures)
        bar = None
        if self.progress:
            from tqdm import tqdm

            bar = tqdm(total=len(futures), desc="tasks", unit="task", leave=False)
        start = time.perf_counter()
        try:
            for future in as_completed(futures):
                i = index[future.key]
                try:
                    outcomes[i] = Outcome(labels[i], future.result())
                except Exception as exc:  # noqa: BLE001 - a task's own failure
                    outcomes[i] = Outcome(labels[i], error=exc)
                if on_result is not None:
                    on_result(i, outcomes[i])
                done = sum(o is not None for o in outcomes)
                left = [labels[j] for j, o in enumerate(outcomes) if o is None]
                elapsed = time.perf_counter() - start
                eta = elapsed / done * (len(futures) - done)
                if bar is not None:
                    bar.set_postfix_str(f"in flight: {', '.join(left[:3])}"
                                        + ("..." if len(left) > 3 else ""))
                    bar.update(1)
                log(f"cluster: {labels[i]} {'done' if outcomes[i].ok else 'failed'} "
                    f"({done}/{len(futures)}; about {eta:.0f} s left)")
        except BaseException:
            self.client.cancel(futures)                   # Ctrl-C: the cluster stops this work
            raise
        finally:
            if bar is not None:
                bar.close()
            watch.__exit__(None, None, None)
        return outcomes


@contextlib.contextmanager
def open_executor(*, workers: int | None = None, scheduler: str | None = None,
                  progress: bool = True, log=None):
    """The executor the flags ask for: ``SerialExecutor`` without either,
    a ``LocalCluster`` of ``workers`` processes, or the cluster at
    ``scheduler``; the cluster is closed on the way out."""
    log = log or (lambda msg: None)
    if not workers and not scheduler:
        yield SerialExecutor()
        return
    try:
        import distributed
    except ImportError:
        raise ClusterUnavailable(
            "--workers / --scheduler need the optional dask and distributed packages: "
            "pip install 'lighting-compare[cluster]' (or .venv/bin/pip install dask distributed)"
        ) from None
    cluster = None
    if scheduler:
        try:
            client = distributed.Client(scheduler, timeout="10s")
        except OSError as exc:
            raise ClusterUnavailable(f"--scheduler: no Dask scheduler answers at {scheduler} "
                                     f"({exc})") from None
        threads = None
    else:
        cores = os.cpu_count() or 1
        threads = max(1, cores // int(workers))
        cluster = distributed.LocalCluster(n_workers=int(workers), threads_per_worker=1,
                                           processes=True, dashboard_address=":0",
                                           silence_logs=logging.ERROR)
        client = distributed.Client(cluster)
    try:
        client.register_plugin(WorkerSetup(threads), name=WorkerSetup.name)
        executor = DaskExecutor(client, progress=progress)
        if executor.dashboard:
            log(f"cluster: dashboard at {executor.dashboard}")
        yield executor
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
