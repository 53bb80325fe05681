"""What the batches cost: the whole comparison now against the same comparison
before batches existed, side by side in one run.

Issue "Honest headline" renders every rung and the Phong pass's P and P0 in
B = min(8, spp) batches (``compare.render.batches``) and computes the
attribution's noise and intervals from them (``compare.analysis.batch_stats``).
Target: the comparison (``compare_scaled_scene`` with no cache: ladder, Phong
pass, metrics, attribution, validation) no more than 5 % slower than at the
revision before (``--before``, default :data:`BEFORE`), on every scene.

How: the revision before is checked out into a temporary git worktree, and
two long-lived worker processes (that revision's code and this tree's) each
load the scenes once; the driver then asks them in turn, run by run, to time
one comparison of a scene (after one warm-up per scene, so that kernels are
traced and compiled), so that load from elsewhere slows both alike. The
figure per scene is the ratio of the medians of ``--repeats`` runs. Absolute
times on a shared machine are noise; the ratios are the result.

Exits 1 when a target is missed.

Run: ``.venv/bin/python benchmarks/bench_batches.py [--quality preview]
[--repeats 5] [--before REV] [SCENE ...]`` (needs git and the repository's
history, as a clone has it).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: The last commit before the batches (issue "Honest headline").
BEFORE = "b83c98c"
TARGET = 1.05

WORKER = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
from compare.analysis.comparison import compare_scaled_scene
from compare.analysis.quality import resolve_quality, scaled_scene
from compare.render.cache import Cache
from compare.scene import load_scene
quality = resolve_quality(sys.argv[2])
scenes = {}
print("ready", flush=True)
for line in sys.stdin:
    path = line.strip()
    if path not in scenes:
        scenes[path] = scaled_scene(load_scene(path), quality)
    start = time.perf_counter()
    compare_scaled_scene(scenes[path], quality, cache=Cache(enabled=False))
    print(json.dumps(time.perf_counter() - start), flush=True)
"""


class Worker:
    """A process that times one comparison per line of input (a scene path)."""

    def __init__(self, root: Path, quality: str):
        self.proc = subprocess.Popen(
            [sys.executable, "-c", WORKER, str(root), quality],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            cwd=root,
        )
        if self.proc.stdout.readline().strip() != "ready":
            raise SystemExit(f"the worker in {root} did not start")

    def time(self, path: Path) -> float:
        self.proc.stdin.write(f"{path}\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit(f"a worker stopped while comparing {path}")
        return float(json.loads(line))

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", type=Path)
    parser.add_argument("--quality", default="preview")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--before", default=BEFORE, help="the revision to compare with")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from compare.cli import suite_paths

    paths = [p.resolve() for p in args.scenes] or suite_paths(ROOT / "scenes")
    with tempfile.TemporaryDirectory(prefix="bench-batches-") as tmp:
        old_root = Path(tmp) / "before"
        subprocess.run(
            ["git", "worktree", "add", "--detach", str(old_root), args.before],
            cwd=ROOT,
            check=True,
            capture_output=True,
        )
        try:
            old, new = Worker(old_root, args.quality), Worker(ROOT, args.quality)
            failed = False
            print(f"{'scene':26s} {'before s':>9s} {'now s':>9s} {'ratio':>7s}  target <= {TARGET}")
            for path in paths:
                old.time(path), new.time(path)  # warm-up: kernels traced and compiled
                times = {"old": [], "new": []}
                for _ in range(args.repeats):
                    times["old"].append(old.time(path))
                    times["new"].append(new.time(path))
                before, now = (statistics.median(times[k]) for k in ("old", "new"))
                ratio = now / before
                failed |= ratio > TARGET
                flag = "" if ratio <= TARGET else "  MISSED"
                print(f"{path.stem:26s} {before:9.3f} {now:9.3f} {ratio:7.3f}{flag}", flush=True)
            old.close()
            new.close()
        finally:
            subprocess.run(
                ["git", "worktree", "remove", "--force", str(old_root)], cwd=ROOT, check=False
            )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
