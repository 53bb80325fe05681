"""Executors: where the pipeline's tasks run, this process (the default) or a Dask cluster.

An *executor* maps a task function over a list of keyword dicts and returns
one :class:`Outcome` per item, in input order, whatever order they finished
in, so that a cluster run gives the same numbers, bit for bit, as a serial
run with the same seeds (every render is a deterministic function of its
scene, spp and seed). Its protocol, the one :mod:`compare.pipeline.run`
relies on::

    executor.in_process         # True: the tasks run in this process
    executor.map(fn, items, labels, *, log=None, on_result=None, order=None,
                 prepare=None) -> list[Outcome]

``prepare(i, kwargs) -> kwargs`` is called on each item as it is handed to
a worker (the client's cache lookup, done as late as possible so that a
serial run holds one scene's cached renders at a time); ``on_result(i,
outcome)`` in this process as each task finishes; ``order``: a permutation
of the indices to submit in (the biggest first, so that the last task to
start is a small one).

``SerialExecutor``
    each task in this process, one after the other (``order`` ignored).
``DaskExecutor``
    a ``distributed.Client``: ``--workers N`` starts a ``LocalCluster`` of N
    worker processes (one thread each; each process's Dr.Jit thread pool gets
    its share of the cores, its Mitsuba variant and libLLVM set by
    :class:`~compare.pipeline.worker.WorkerSetup` as it starts, restarted workers included);
    ``--scheduler ADDRESS`` joins an existing cluster. A worker that dies
    mid-task (killed, out of memory) has its task run again on another
    worker, by the scheduler, up to ``distributed.scheduler.allowed-failures``
    times (Dask's default 3); each such loss is logged. A task that raises
    fails alone: its :class:`Outcome` carries the error, the other tasks
    finish. Ctrl-C cancels every task of the cluster and closes the client.
    One progress bar over the tasks names the ones in flight and estimates
    the time left; the dashboard's address is printed when there is one.

``dask`` and ``distributed`` are an optional extra
(``pip install lighting-compare[cluster]``); :func:`open_executor` says so
when a flag needs them and they are missing. This module imports neither at
the top, so that the serial road never loads them.
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time
from dataclasses import dataclass

from tqdm import tqdm

from compare.analysis.budget import COMPARISON_PROCESS_BYTES, available_bytes

__all__ = [
    "Outcome",
    "SerialExecutor",
    "DaskExecutor",
    "open_executor",
    "ClusterUnavailable",
    "TaskFailed",
    "probe_scheduler",
    "connect_timeout",
    "max_local_workers",
    "check_worker_count",
    "CONNECT_TIMEOUT",
    "CONNECT_TIMEOUT_ENV",
]


class ClusterUnavailable(RuntimeError):
    """``--workers`` / ``--scheduler`` without dask + distributed installed, or no cluster there."""


class TaskFailed(RuntimeError):
    """Some tasks failed; ``failures`` is [(label, exception)] (the others finished)."""

    def __init__(self, failures):
        self.failures = list(failures)
        lines = [f"{label}: {type(exc).__name__}: {exc}" for label, exc in self.failures]
        super().__init__("; ".join(lines))

    @classmethod
    def check(cls, outcomes, also=()) -> None:
        """Raise TaskFailed naming every failed one of ``outcomes`` (and the
        (label, exception) pairs of ``also``, failures found before any
        task ran); nothing when all succeeded."""
        failures = list(also) + [(o.label, o.error) for o in outcomes if not o.ok]
        if failures:
            raise cls(failures) from failures[0][1]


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
# Executors
# ----------------------------------------------------------------------------


class SerialExecutor:
    """Each task in this process, in order (the default)."""

    dashboard = None
    in_process = True

    def map(
        self,
        fn,
        items: list[dict],
        labels: list[str],
        *,
        log=None,
        on_result=None,
        order=None,
        prepare=None,
    ) -> list[Outcome]:
        """See the module doc; ``order`` is ignored here (the tasks run in
        input order). A task's Exception is its Outcome's ``error``; anything
        else (KeyboardInterrupt) stops the loop."""
        out = []
        for i, (kwargs, label) in enumerate(zip(items, labels)):
            try:
                outcome = Outcome(label, fn(**(prepare(i, kwargs) if prepare else kwargs)))
            except Exception as exc:  # noqa: BLE001 - the caller reports each task's failure
                outcome = Outcome(label, error=exc)
            out.append(outcome)
            if on_result is not None:
                on_result(i, outcome)
        return out


class _WorkerWatch:
    """Logs every worker that leaves the cluster while tasks run (killed, out
    of memory): the scheduler runs its tasks again on another worker. Polls
    the scheduler's worker list every ``period`` seconds in a thread."""

    def __init__(self, client, log, period: float = 0.5):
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
                self.log(
                    f"cluster: worker {gone} left while tasks were running (killed or out of "
                    "memory); the scheduler runs its tasks again on another worker"
                )
            self._known = now | self._known if not (self._known - now) else now

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=2 * self.period)


class DaskExecutor:
    """Tasks on a ``distributed.Client`` (see the module docstring)."""

    in_process = False

    def __init__(self, client, *, progress: bool = True):
        self.client = client
        self.progress = progress
        self.dashboard = getattr(client, "dashboard_link", None)

    def map(
        self,
        fn,
        items: list[dict],
        labels: list[str],
        *,
        log=None,
        on_result=None,
        order=None,
        prepare=None,
    ) -> list[Outcome]:
        """Submit every task in ``order`` (see the module doc); the results
        keep the input order."""
        from distributed import as_completed  # noqa: PLC0415 - distributed is an optional extra, never loaded on the serial road

        log = log or (lambda msg: None)
        watch = _WorkerWatch(self.client, log).__enter__()
        order = list(order) if order is not None else list(range(len(items)))
        submitted = {
            i: self.client.submit(
                fn,
                **(prepare(i, items[i]) if prepare else items[i]),
                key=f"{labels[i]}-{i}-{os.getpid()}-{time.time_ns()}",
                pure=False,
            )
            for i in order
        }
        futures = [submitted[i] for i in range(len(items))]
        index = {f.key: i for i, f in enumerate(futures)}
        outcomes: list[Outcome | None] = [None] * len(futures)
        bar = None
        if self.progress:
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
                    bar.set_postfix_str(
                        f"in flight: {', '.join(left[:3])}" + ("..." if len(left) > 3 else "")
                    )
                    bar.update(1)
                log(
                    f"cluster: {labels[i]} {'done' if outcomes[i].ok else 'failed'} "
                    f"({done}/{len(futures)}; about {eta:.0f} s left)"
                )
        except BaseException:
            self.client.cancel(futures)  # Ctrl-C: the cluster stops this work
            raise
        finally:
            if bar is not None:
                bar.close()
            watch.__exit__(None, None, None)
        return outcomes


#: The connect and handshake time-out for ``--scheduler``, seconds (default and
#: the environment variable that changes it; ``--connect-timeout`` wins).
CONNECT_TIMEOUT = 10.0
CONNECT_TIMEOUT_ENV = "LIGHTING_COMPARE_CONNECT_TIMEOUT"
#: Dask's default scheduler port, for an address given without one.
DASK_PORT = 8786
#: A Dask message starts with its length (8 bytes, little-endian); a first
#: message longer than this is not a Dask handshake (an HTTP reply read as a
#: length is exabytes).
HANDSHAKE_MAX_BYTES = 64 * 2**20
#: ``--workers``: at most this many worker processes per core ...
WORKERS_PER_CORE = 4
#: ... and one per this much available memory: a worker process running one
#: comparison (:data:`compare.analysis.budget.COMPARISON_PROCESS_BYTES`, measured)
#: with room for its renders.
WORKER_BYTES = 2 * COMPARISON_PROCESS_BYTES


#: The longest ``--connect-timeout`` (and ``$LIGHTING_COMPARE_CONNECT_TIMEOUT``),
#: seconds: an hour is far past any handshake, and the socket's time-out must
#: fit the platform's time_t (1e308 s raised OverflowError).
MAX_CONNECT_TIMEOUT = 3600.0


def connect_timeout() -> float:
    """The ``--scheduler`` time-out: ``$LIGHTING_COMPARE_CONNECT_TIMEOUT`` or
    :data:`CONNECT_TIMEOUT` seconds; ClusterUnavailable for a value that is
    not a number > 0 and at most :data:`MAX_CONNECT_TIMEOUT`."""
    text = os.environ.get(CONNECT_TIMEOUT_ENV)
    if text is None:
        return CONNECT_TIMEOUT
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (0 < value <= MAX_CONNECT_TIMEOUT):
        raise ClusterUnavailable(
            f"{CONNECT_TIMEOUT_ENV}: found {text!r}, expected a number of seconds > 0 and "
            f"at most {MAX_CONNECT_TIMEOUT:g}"
        )
    return value


def _host_port(address: str) -> tuple[str, int] | None:
    """(host, port) of a ``tcp://host:port`` or ``host:port`` address; None for
    another scheme (tls://, ucx://, inproc://: left to Dask)."""
    scheme, sep, rest = address.partition("://")
    if not sep:
        rest, scheme = address, "tcp"
    if scheme != "tcp":
        return None
    host, sep, port = rest.rstrip("/").rpartition(":")
    if not sep:
        return rest, DASK_PORT
    try:
        number = int(port)
    except ValueError:
        raise ClusterUnavailable(
            f"--scheduler: found {address!r}, expected tcp://HOST:PORT with a port number"
        ) from None
    if not 0 < number < 65536:
        raise ClusterUnavailable(
            f"--scheduler: found port {number} in {address!r}, expected 1 to 65535"
        )
    return host.strip("[]"), number


def probe_scheduler(address: str, *, timeout: float) -> None:
    """Make sure a Dask scheduler answers at ``address`` before Dask is given
    it: connect within ``timeout`` seconds and read the first 8 bytes of its
    handshake (a Dask server speaks first: the length of its handshake
    message). Nothing listening, silence, or bytes that are not a Dask
    message length (an HTTP server's ``HTTP/1.1 400``) raise
    ClusterUnavailable naming the address, the reason and the time-out's
    option, instead of a hang or Dask reading the peer's bytes as a length."""
    import socket  # noqa: PLC0415 - only a --scheduler run opens a socket
    import struct  # noqa: PLC0415 - only a --scheduler run reads a handshake

    where = _host_port(address)
    if where is None:
        return
    change = f"(--connect-timeout or ${CONNECT_TIMEOUT_ENV} to wait longer)"
    try:
        with socket.create_connection(where, timeout=timeout) as sock:
            sock.settimeout(timeout)
            first = b""
            while len(first) < 8:
                chunk = sock.recv(8 - len(first))
                if not chunk:
                    break
                first += chunk
    except TimeoutError:
        raise ClusterUnavailable(
            f"--scheduler: {address} did not answer within {timeout:g} s: "
            f"not a Dask scheduler, or one too busy to answer {change}"
        ) from None
    except OSError as exc:
        raise ClusterUnavailable(
            f"--scheduler: no Dask scheduler answers at {address} ({exc.strerror or exc})"
        ) from None
    if len(first) < 8:
        raise ClusterUnavailable(
            f"--scheduler: {address} closed the connection without a Dask "
            f"handshake (it sent {first!r}): not a Dask scheduler"
        )
    (length,) = struct.unpack("<Q", first)
    if length == 0 or length > HANDSHAKE_MAX_BYTES:
        raise ClusterUnavailable(
            f"--scheduler: {address} answers, but not in Dask's protocol "
            f"(it sent {first!r}): not a Dask scheduler"
        )


def max_local_workers() -> tuple[int, str]:
    """The most ``--workers`` this machine takes, and why: at most
    :data:`WORKERS_PER_CORE` per core and one per :data:`WORKER_BYTES` of the
    memory available now."""
    cores = os.cpu_count() or 1
    by_cores = WORKERS_PER_CORE * cores
    free = available_bytes()
    by_memory = max(1, int(free // WORKER_BYTES)) if free else by_cores
    why = f"{cores} core(s), at most {WORKERS_PER_CORE} workers each" + (
        f"; {free / 2**30:.1f} GiB available, {WORKER_BYTES / 2**30:.1f} GiB per worker"
        if free
        else ""
    )
    return min(by_cores, by_memory), why


def check_worker_count(workers: int) -> None:
    """ClusterUnavailable (exit 2) for more local workers than :func:`max_local_workers`."""
    most, why = max_local_workers()
    if workers > most:
        raise ClusterUnavailable(
            f"--workers: found {workers}, expected at most {most} on this machine ({why})"
        )


@contextlib.contextmanager
def open_executor(
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    log=None,
    timeout: float | None = None,
):
    """The executor the flags ask for: ``SerialExecutor`` without either,
    a ``LocalCluster`` of ``workers`` processes (at most
    :func:`max_local_workers`), or the cluster at ``scheduler``, checked by
    :func:`probe_scheduler` first and joined within ``timeout`` seconds
    (default :func:`connect_timeout`); the cluster is closed on the way out.
    ClusterUnavailable (exit 2) with the reason otherwise."""
    log = log or (lambda msg: None)
    if not workers and not scheduler:
        yield SerialExecutor()
        return
    if workers:
        check_worker_count(int(workers))
    try:
        import distributed  # noqa: PLC0415 - distributed is an optional extra, never loaded on the serial road
    except ImportError:
        raise ClusterUnavailable(
            "--workers / --scheduler need the optional dask and distributed packages: "
            "pip install 'lighting-compare[cluster]' (or .venv/bin/pip install dask distributed)"
        ) from None
    cluster = None
    if scheduler:
        wait = connect_timeout() if timeout is None else timeout
        probe_scheduler(scheduler, timeout=wait)
        try:
            client = distributed.Client(scheduler, timeout=f"{wait}s")
        except (OSError, TimeoutError) as exc:
            raise ClusterUnavailable(
                f"--scheduler: no Dask scheduler answers at {scheduler} ({exc})"
            ) from None
        threads = None
    else:
        cores = os.cpu_count() or 1
        threads = max(1, cores // int(workers))
        cluster = distributed.LocalCluster(
            n_workers=int(workers),
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=logging.ERROR,
        )
        client = distributed.Client(cluster)
    try:
        from compare.pipeline.worker import WorkerSetup  # noqa: PLC0415 - it imports distributed, an optional extra never loaded on the serial road

        client.register_plugin(WorkerSetup(threads), name=WorkerSetup.name)
        executor = DaskExecutor(client, progress=progress)
        if executor.dashboard:
            log(f"cluster: dashboard at {executor.dashboard}")
        yield executor
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
