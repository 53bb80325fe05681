"""Scale-out figures (issue "Scale out", Speed): serial against a local Dask
cluster on this machine, and what a bigger cluster would see per task.

1. The preview suite's report, serial and with ``--workers 2`` (fresh, no
   cache, each in its own process, one after the other): wall seconds each
   and their ratio; target ``--workers 2`` / serial <= 1.05 (no slower, up to
   the noise of a shared machine); exits 1 when missed.
2. A simulated cluster of more workers than cores (``--simulate N`` local
   workers, default 8 on this 2-core machine): the scheduling overhead per
   task, from the wall time of 400 trivial tasks; and per suite scene, the
   bytes a comparison task moves (its pickled inputs: the scene as data, the
   cached renders sent along; its pickled output: the comparison with every
   image, and the renders for the client's cache) and its serial duration.
   From those, the makespan of the final-quality suite on 8 and 64 workers
   (tasks 16x a preview task's work: 2x the resolution, 4x the spp), as
   max(longest task, total work / workers) plus the overhead: what the
   closing note reports.

Run: ``.venv/bin/python benchmarks/bench_cluster.py [--skip-suite] [--simulate 8]``.
"""

from __future__ import annotations

import argparse
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

TARGET = 1.05
#: A final-quality task does this many times a preview task's work (2x2 pixels, 4x spp).
FINAL_FACTOR = 16


def _report(extra: list) -> float:
    with tempfile.TemporaryDirectory(prefix="lc-bench-cluster-") as tmp:
        start = time.perf_counter()
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "compare",
                "report",
                "--out",
                tmp,
                "--quiet",
                "--no-cache",
                *extra,
            ],
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
        seconds = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"report {extra} failed:\n{proc.stderr[-2000:]}")
    return seconds


def _noop(i):
    return i


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--skip-suite", action="store_true", help="skip the serial / --workers 2 runs")
    p.add_argument("--simulate", type=int, default=8)
    args = p.parse_args(argv)
    ok = True
    if not args.skip_suite:
        serial = _report([])
        two = _report(["--workers", "2"])
        ok = two / serial <= TARGET
        print(
            f"preview suite report: serial {serial:.1f} s, --workers 2 {two:.1f} s, ratio "
            f"{two / serial:.2f} (target <= {TARGET}) {'ok' if ok else 'MISSED'}"
        )

    from compare.cli import suite_paths
    from compare.pipeline import open_executor, plan_scenes, run_task

    with open_executor(workers=args.simulate, progress=False) as executor:
        client = executor.client
        client.gather(client.map(_noop, range(8)))  # warm
        start = time.perf_counter()
        client.gather(client.map(_noop, range(400), pure=False))
        per_task = (time.perf_counter() - start) / 400
    print(
        f"{args.simulate} local workers on this machine: {per_task * 1e3:.2f} ms of scheduling "
        "per trivial task"
    )

    rows = []
    for path in suite_paths(ROOT / "scenes"):
        [task] = plan_scenes([path], "preview").tasks
        kwargs = {"task": task, "cached": {}}
        start = time.perf_counter()
        result = run_task(**kwargs)
        seconds = time.perf_counter() - start
        sent = len(pickle.dumps(kwargs, protocol=pickle.HIGHEST_PROTOCOL))
        back = len(pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL))
        rows.append((path.stem, seconds, sent, back))
        print(
            f"  {path.stem:<26} {seconds:6.2f} s  in {sent / 1e3:8.1f} kB  out {back / 1e6:6.2f} MB"
        )
    total = sum(r[1] for r in rows)
    longest = max(r[1] for r in rows)
    moved = sum(r[3] for r in rows)
    print(
        f"preview suite: {len(rows)} tasks, {total:.1f} s of work, longest {longest:.1f} s, "
        f"{moved / 1e6:.1f} MB back to the client"
    )
    for n in (8, 64):
        work = total * FINAL_FACTOR
        span = max(longest * FINAL_FACTOR, work / n) + len(rows) * per_task
        print(
            f"final quality on {n} workers: about {span:.0f} s (serial {work:.0f} s; longest "
            f"task {longest * FINAL_FACTOR:.0f} s; {len(rows)} tasks, so at most {len(rows)} "
            f"workers are busy; {moved * 4 / 1e6:.0f} MB moved)"
        )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
