"""The report's cost on the default suite: cold and warm totals, and each page alone.

Runs ``build_report`` twice in one process on ``scenes/*.toml`` with a fresh
temporary cache and output folder (cold: every reference rendered, and the
Dr.Jit kernels compiled; warm: references from the cache), keeping the warm
run's comparisons. Then it times the page alone: ``render_scene_page`` of
each scene's finished comparison (images, error maps, charts, JSON and HTML;
no rendering and no metrics), the median of ``--repeat`` writes, after the
builds, so the one-off costs of a process (imports, template compilation)
are not in it.

Every figure is printed against its limit, with ``ok`` or ``MISSED``::

    page  soft_shadows        0.212 s   limit 0.5 s   ok
    ...
    cold  58.1 s   limit 180 s   ok

and the script exits 1 when any figure misses its limit (0 when all are met,
2 for bad arguments). Limits (2-core machine, llvm variant) exist for
``preview`` (issue 9: a page under 0.5 s a scene; the report cold under
180 s and warm under 30 s); other qualities print their figures without
limits.

Run: ``.venv/bin/python benchmarks/bench_report.py [--quality preview|final|tiny]
[--pages-only] [--repeat N]``. ``--pages-only`` skips the two builds: it
computes the comparisons with the project's reference cache
(``$LIGHTING_COMPARE_CACHE`` or ``.cache/lighting-compare``, so only the
first run renders the references) and times the pages alone.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

#: Limits in seconds per quality: the report cold and warm, and one page alone.
TARGETS = {"preview": {"cold": 180.0, "warm": 30.0, "page": 0.5}}


def _check(label: str, value: float, limit: float | None, note: str = "", width: int = 28) -> bool:
    """Print one figure against its limit; True when it is met (or has no limit)."""
    if limit is None:
        print(f"{label:<{width}} {value:8.3f} s   (no limit at this quality){note}")
        return True
    met = value < limit
    print(
        f"{label:<{width}} {value:8.3f} s   limit {limit:g} s   {'ok' if met else 'MISSED'}{note}"
    )
    return met


def _pages(comparisons, out: Path, repeat: int) -> dict[str, tuple[float, float]]:
    """(median wall seconds, median CPU seconds of this process) of
    ``render_scene_page`` per scene, each on a finished comparison."""
    from compare.report.build import render_scene_page, scene_slug

    times = {}
    for c in comparisons:
        walls, cpus = [], []
        for k in range(repeat):
            start, cpu = time.perf_counter(), time.process_time()
            render_scene_page(c, out / f"{scene_slug(c.scene.name)}-{k}")
            walls.append(time.perf_counter() - start)
            cpus.append(time.process_time() - cpu)
        times[c.scene.name] = (statistics.median(walls), statistics.median(cpus))
    return times


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quality", default="preview", choices=["preview", "final", "tiny"])
    parser.add_argument(
        "--pages-only",
        action="store_true",
        help="skip the cold and warm builds; time the pages alone",
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=3,
        help="page writes per scene, the median is reported (default 3)",
    )
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error("--repeat must be >= 1")

    from compare import pipeline
    from compare.analysis.comparison import compare_scene
    from compare.cli import suite_paths
    from compare.pipeline import tasks as pipeline_tasks
    from compare.render.cache import Cache

    limits = TARGETS.get(args.quality, {})
    scenes = suite_paths(ROOT / "scenes")
    met = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cache = Cache() if args.pages_only else Cache(tmp / "cache")
        comparisons = []
        totals = {}
        if args.pages_only:
            for s in scenes:
                comparisons.append(compare_scene(s, quality=args.quality, cache=cache))
        else:
            real = pipeline_tasks.compare_scaled_scene
            for label in ("cold", "warm"):
                comparisons.clear()

                def keep(*a, **kw):
                    c = real(*a, **kw)
                    comparisons.append(c)
                    return c

                pipeline_tasks.compare_scaled_scene = keep
                try:
                    start = time.perf_counter()
                    pipeline.build_report(
                        scenes, out_dir=tmp / "reports", quality=args.quality, cache=cache, log=None
                    )
                    totals[label] = time.perf_counter() - start
                finally:
                    pipeline_tasks.compare_scaled_scene = real
                print(
                    f"{label}: {totals[label]:.1f} s ({len(scenes)} scenes, quality "
                    f"{args.quality}, cache hits so far {cache.hits})",
                    flush=True,
                )
        pages = _pages(comparisons, tmp / "pages", args.repeat)

    print()
    print(
        f"page alone (render_scene_page of a finished comparison, median of {args.repeat}), "
        f"quality {args.quality}; the limit is on wall time, CPU time (all threads of "
        f"this process) shown beside it:"
    )
    for name, (wall, cpu) in pages.items():
        met.append(_check(f"  page  {name}", wall, limits.get("page"), f"   (CPU {cpu:.3f} s)"))
    walls = [w for w, _ in pages.values()]
    print(
        f"  mean {statistics.mean(walls):.3f} s, max {max(walls):.3f} s over {len(pages)} "
        f"scenes; {os.getloadavg()[0]:.2f} load average on {os.cpu_count()} cores "
        "(other work on the machine slows every figure)"
    )
    if totals:
        print()
        print(f"report totals (build_report of {len(scenes)} scenes):")
        for label in ("cold", "warm"):
            met.append(_check(f"  {label}", totals[label], limits.get(label)))
        print(f"  warm / cold = {totals['warm'] / totals['cold']:.2f}")
    else:
        print("report totals: not measured (--pages-only)")
    missed = met.count(False)
    print()
    print("all targets met" if not missed else f"{missed} target(s) MISSED")
    return 0 if not missed else 1


if __name__ == "__main__":
    sys.exit(main())
