"""End-to-end time of the report on the default suite: cold cache, then warm.

Runs ``build_report`` twice in one process on ``scenes/*.toml`` with a fresh
temporary cache and output folder, and prints both times and their ratio
(targets on 2 cores at ``preview``: cold < 180 s, warm < 30 s). The first
run also pays for compiling the Dr.Jit kernels.

Run: ``.venv/bin/python benchmarks/bench_report.py [--quality preview|final]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

TARGETS = {"preview": (180.0, 30.0)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quality", default="preview", choices=["preview", "final", "tiny"])
    args = parser.parse_args()

    from compare.render.cache import Cache
    from compare.report.build import build_report

    scenes = sorted((ROOT / "scenes").glob("*.toml"))
    with tempfile.TemporaryDirectory() as tmp:
        cache = Cache(Path(tmp) / "cache")
        times = []
        for label in ("cold", "warm"):
            start = time.perf_counter()
            build_report(scenes, out_dir=Path(tmp) / "reports", quality=args.quality,
                         cache=cache, log=None)
            times.append(time.perf_counter() - start)
            print(f"{label}: {times[-1]:.1f} s ({len(scenes)} scenes, quality {args.quality}, "
                  f"cache hits so far {cache.hits})")
    cold, warm = times
    print(f"warm / cold = {warm / cold:.2f}")
    if args.quality in TARGETS:
        t_cold, t_warm = TARGETS[args.quality]
        print(f"cold {cold:.1f} s (target < {t_cold:.0f} s) {'ok' if cold < t_cold else 'MISSED'}; "
              f"warm {warm:.1f} s (target < {t_warm:.0f} s) {'ok' if warm < t_warm else 'MISSED'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
