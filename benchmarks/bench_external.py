"""What an outside image adds to a comparison, against its own metrics' cost.

Issue "Validate anyone's Phong": an external variant (``compare --test
NAME=FILE``, ``--external``) must add no more to a comparison than its own
metrics cost. Measured here, side by side in one process: the comparison of
each scene (``compare_scaled_scene``, the cache warm, so that both runs do
the same rendering) without and with one image rendered elsewhere (the
classic Phong image at the pixel centres, 1.02 times brighter: any image of
the right size costs the same), interleaved run by run so that load from
elsewhere slows both alike. Its own cost is what the comparison times for it:
its metrics and maps (``metrics external-*``), their intervals and noise
term (``intervals external-*``) and its attribution (``attribution external-*``).

Figure per scene: (median with - median without) / median own cost.
Target: <= 1.15 (the image's checks and its entry in the comparison are
the rest). Exits 1 when a target is missed.

Run: ``.venv/bin/python benchmarks/bench_external.py [--quality preview]
[--repeats 5] [SCENE ...]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from compare.analysis.comparison import compare_scaled_scene  # noqa: E402
from compare.analysis.quality import resolve_quality, scaled_scene  # noqa: E402
from compare.render.cache import Cache  # noqa: E402
from compare.render.phong import PhongOptions, render_phong  # noqa: E402
from compare.scene import load_scene  # noqa: E402

TARGET = 1.15
DEFAULT_SCENES = ("lambert_plane", "cornell_box", "spot_light", "glossy_spheres")


def measure(path: Path, quality, repeats: int) -> dict:
    scene = scaled_scene(load_scene(path), quality)
    image = 1.02 * render_phong(scene, PhongOptions(), pixel_centers=True).image
    cache = Cache(tempfile.mkdtemp(prefix="bench-external-"))
    compare_scaled_scene(scene, quality, cache=cache)  # warm: rungs cached, kernels compiled
    compare_scaled_scene(scene, quality, cache=cache, external={"x": image})
    without, with_, own = [], [], []
    for _ in range(repeats):
        start = time.perf_counter()
        compare_scaled_scene(scene, quality, cache=cache)
        without.append(time.perf_counter() - start)
        start = time.perf_counter()
        c = compare_scaled_scene(scene, quality, cache=cache, external={"x": image})
        with_.append(time.perf_counter() - start)
        own.append(sum(v for k, v in c.timings.items() if k.endswith("external-x")))
    extra = statistics.median(with_) - statistics.median(without)
    cost = statistics.median(own)
    return {
        "scene": scene.name,
        "without_s": statistics.median(without),
        "with_s": statistics.median(with_),
        "extra_s": extra,
        "own_s": cost,
        "ratio": extra / cost,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenes", nargs="*")
    parser.add_argument("--quality", default="preview")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    quality = resolve_quality(args.quality)
    paths = [Path(p) for p in args.scenes] or [
        ROOT / "scenes" / f"{n}.toml" for n in DEFAULT_SCENES
    ]
    ok = True
    print(f"quality {quality.name}, median of {args.repeats}, interleaved, cache warm")
    for path in paths:
        r = measure(path, quality, args.repeats)
        hit = r["ratio"] <= TARGET
        ok &= hit
        print(
            f"{r['scene']:<20} without {r['without_s']:.3f} s  with {r['with_s']:.3f} s  "
            f"extra {r['extra_s'] * 1e3:7.1f} ms  its metrics, intervals, attribution "
            f"{r['own_s'] * 1e3:7.1f} ms  ratio {r['ratio']:.2f} (target <= {TARGET}) "
            f"{'ok' if hit else 'MISSED'}"
        )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
