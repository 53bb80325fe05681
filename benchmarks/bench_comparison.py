"""Every render of a comparison against its limit, measured side by side in one run.

For each scene of the default suite (or the scenes given), at one quality:

``rung``        each rendered rung through the project
                (:func:`compare.render.ladder.render_ladder` with no cache), against
                its **limit**: Mitsuba alone rendering the same compiled scene with
                the same integrator inside ``moment``, the same spp, resolution
                and passes (the integrator's own ``render`` once per pass of
                :func:`compare.render.passes.pass_plan`), its tensor delivered to
                numpy. R0's limit is Mitsuba's ``direct`` with one emitter sample per
                light (``emitter_samples`` = the number of emitters, no BSDF
                samples). R4's is Mitsuba rendering the scene compiled in the
                spectral variant (the same compile as the project's R4, its
                ``moment`` made in that variant once, outside the timing): a
                spectral render itself takes about twice R3's RGB one
                (measured), which no RGB limit would allow for. Target: each
                rung <= 1.15 x its limit, R0 <= 1.5 x.
``phong``       the comparison's one Phong pass (every variant, mask and batched
                colour it asks for: ``compare.analysis.comparison.phong_pass_request``), against
                its limit, the bare ray casts it needs: an integrator in ``moment``
                that only intersects each camera ray and casts the pass's shadow rays
                (one per point, directional and ``center`` light, an environment
                map's 16 median-cut lights, N per area light
                for ``samples:N``, and on mesh scenes three more per light for the
                Gouraud variant's vertices), same spp, seed and passes. Target <= 2 x;
                also part of the comparison's limits.
``comparison``  :func:`compare.analysis.comparison.compare_scene` with no cache
                (the whole comparison: ladder, the Phong pass, metrics, attribution,
                validation), against the sum of its renders' limits (the rungs' and
                the Phong pass's) plus the comparison's own metric time.
                Target <= 1.3 x.
``metrics``     the comparison's metric time (every variant's
                :func:`compare.analysis.metrics.compute_all`, the ``metrics *``
                entries of its timings) against the sum of its renders' limits
                (the rungs' and the Phong pass's). Target <= 0.5 x.

Each figure is the median of ``--repeats`` runs (more for renders shorter
than a second, up to 50, so that each side runs about a second) after one
warm-up (kernels traced, compiled and cached), the project's and Mitsuba's
runs interleaved so that load from elsewhere slows both alike. Absolute times on a shared machine
are noise; the ratios are the result. ``--memory`` also runs the whole suite
at the chosen quality in a fresh process and prints its peak resident memory.

Exits 1 when any target is missed.

Run: ``.venv/bin/python benchmarks/bench_comparison.py [--quality preview|final]
[--repeats 3] [--memory] [SCENE ...]``.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

TARGET_RUNG = 1.15
TARGET_R0 = 1.5
TARGET_COMPARISON = 1.3
TARGET_PHONG = 2.0
TARGET_METRICS = 0.5


def _limit_integrator(mi, rung, scene, compiled):
    """The Mitsuba integrator that is the rung's limit (module docstring)."""
    if rung.integrator == "matched":
        return {
            "type": "direct",
            "emitter_samples": len(compiled.mi_scene.emitters()),
            "bsdf_samples": 0,
        }
    return rung.integrator_dict(scene)


def _is_moment(integrator) -> bool:
    return not isinstance(integrator, dict) and integrator.class_name() == "MomentIntegrator"


def _limit(mi, compiled, integrator, spp: int, seed: int):
    """Mitsuba alone: moment around ``integrator`` (a dict or an integrator;
    a moment integrator as it is), the integrator's own render() per pass, its
    tensor delivered to numpy."""
    import numpy as np

    from compare.render.passes import pass_plan, pass_seed

    moment = (
        integrator
        if _is_moment(integrator)
        else mi.load_dict({"type": "moment", "nested": integrator})
    )
    cam = compiled.scene.camera
    for index, n in enumerate(pass_plan(cam.width, cam.height, spp)):
        np.asarray(moment.render(compiled.mi_scene, 0, pass_seed(seed, index), n))


def _rays_integrator(mi, scene, samples: int, *, gouraud: bool = False):
    """The bare ray casts of the comparison's Phong pass (module docstring); with
    ``gouraud`` also the Gouraud variant's three vertices' shadow rays per light
    (cast from the hit point here: the same number of rays)."""
    import drjit as dr

    from compare.render.phong import DirectionalSource, area_sources, scene_sources
    from compare.render.phong_options import environment_sources

    centre = [s for s in scene_sources(scene) if not isinstance(s, DirectionalSource)]
    centre += area_sources(scene, "center")
    directions = [s.direction for s in scene_sources(scene) if isinstance(s, DirectionalSource)]
    # an environment map's median-cut lights (the chain variants' lights:16)
    directions += [s.direction for s in environment_sources(scene, "lights:16")]
    points = centre * (4 if gouraud else 1) + area_sources(scene, f"samples:{samples}")
    directions = directions * (4 if gouraud else 1)

    class Rays(mi.SamplingIntegrator):
        def sample(self, mi_scene, sampler, ray, medium=None, active=True):
            si = mi_scene.ray_intersect(ray, mi.RayFlags.All, True, active)
            valid = si.is_valid()
            seen = dr.zeros(mi.Float, dr.width(si.p))
            for p in points:
                seen += dr.select(
                    valid & ~mi_scene.ray_test(si.spawn_ray_to(mi.Point3f(p.position)), valid),
                    1.0,
                    0.0,
                )
            for d in directions:
                seen += dr.select(
                    valid & ~mi_scene.ray_test(si.spawn_ray(-mi.Vector3f(d)), valid), 1.0, 0.0
                )
            return mi.Color3f(seen), valid, []

    return Rays(mi.Properties())


#: Short renders are repeated until each side has run about this long (s), so
#: that a few milliseconds of scheduling noise do not decide a ratio.
MIN_SECONDS = 1.0


def _median_pair(ours, limit, repeats):
    start = time.perf_counter()
    ours(), limit()  # warm-up: trace and compile
    warm = (time.perf_counter() - start) / 2
    repeats = max(repeats, min(50, int(MIN_SECONDS / max(warm, 1e-3)) + 1))
    a, b = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        ours()
        a.append(time.perf_counter() - start)
        start = time.perf_counter()
        limit()
        b.append(time.perf_counter() - start)
    return statistics.median(a), statistics.median(b)


def bench_scene(path: Path, quality: str, repeats: int) -> dict:
    from compare import backend
    from compare.analysis.comparison import QUALITIES, compare_scene, scaled_scene
    from compare.render.cache import Cache
    from compare.render.ladder import Compiles, render_ladder, rung_specs
    from compare.scene import load_scene

    mi = backend.mitsuba()
    raw = load_scene(path)
    scene = scaled_scene(raw, QUALITIES[quality])
    spp, seed = scene.render.spp, scene.render.seed
    compiles = Compiles(scene)
    rows = []
    limits_total = 0.0
    for spec in rung_specs(scene):
        if spec.same_as is not None:
            continue
        rung = spec.rung
        if rung.spectral:
            compiled = compiles.spectral(rung)[0]
            with backend.spectral() as spectral_mi:
                integrator = spectral_mi.load_dict(
                    {"type": "moment", "nested": rung.integrator_dict(scene)}
                )
        else:
            compiled = compiles.get(rung.materials, rung.area_lights)
            integrator = _limit_integrator(mi, rung, scene, compiled)
        ours, limit = _median_pair(
            lambda: render_ladder(
                scene, rungs=(rung.name,), cache=Cache(enabled=False), compiles=compiles
            ),
            lambda: _limit(mi, compiled, integrator, spp, seed),
            repeats,
        )
        target = TARGET_R0 if rung.name == "R0" else TARGET_RUNG
        rows.append(
            {
                "rung": rung.name,
                "ours_s": ours,
                "limit_s": limit,
                "ratio": ours / limit,
                "target": target,
                "ok": ours / limit <= target,
            }
        )
        limits_total += limit

    from compare.analysis.comparison import phong_pass_request
    from compare.render.phong import render_phong_pass

    samples = QUALITIES[quality].samples
    request = phong_pass_request(scene, QUALITIES[quality])
    area = compiles.get("phong", "area")
    rays = _rays_integrator(mi, scene, samples, gouraud="gouraud" in request["variants"])
    ours, limit = _median_pair(
        lambda: render_phong_pass(scene, **request, spp=spp, seed=seed, compiled=area),
        lambda: _limit(mi, area, rays, spp, seed),
        repeats,
    )
    phong_row = {
        "ours_s": ours,
        "limit_s": limit,
        "ratio": ours / limit,
        "target": TARGET_PHONG,
        "ok": ours / limit <= TARGET_PHONG,
    }
    limits_total += limit

    def whole():
        return compare_scene(raw, quality=quality, cache=Cache(enabled=False))

    whole()  # warm-up
    totals, metric_times, phong_times = [], [], []
    for _ in range(repeats):
        start = time.perf_counter()
        c = whole()
        totals.append(time.perf_counter() - start)
        metric_times.append(sum(v for k, v in c.timings.items() if k.startswith("metrics")))
        phong_times.append(c.timings["phong"])
    total = statistics.median(totals)
    metrics = statistics.median(metric_times)
    budget = limits_total + metrics
    return {
        "scene": scene.name,
        "size": [scene.camera.width, scene.camera.height],
        "spp": spp,
        "rungs": rows,
        "comparison_s": total,
        "limits_s": limits_total,
        "metrics_s": metrics,
        "comparison_ratio": total / budget,
        "comparison_target": TARGET_COMPARISON,
        "comparison_ok": total / budget <= TARGET_COMPARISON,
        "metrics_ratio": metrics / limits_total,
        "metrics_target": TARGET_METRICS,
        "metrics_ok": metrics / limits_total <= TARGET_METRICS,
        "phong_s": statistics.median(phong_times),
        "phong": phong_row,
    }


def _memory_child(quality: str, paths):
    from compare.analysis.comparison import compare_scene
    from compare.render.cache import Cache

    start = time.perf_counter()
    for p in paths:
        compare_scene(p, quality=quality, cache=Cache(enabled=False))
    peak_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    print(json.dumps({"peak_gib": peak_kib / 2**20, "seconds": time.perf_counter() - start}))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenes", nargs="*", help="scene files (default: the suite)")
    p.add_argument("--quality", default="preview", choices=["preview", "final", "tiny"])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument(
        "--memory",
        action="store_true",
        help="also the peak resident memory of the whole suite in a fresh process",
    )
    p.add_argument("--json", help="also write the figures to this file")
    p.add_argument("--memory-child", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    from compare.cli import suite_paths

    paths = [Path(s) for s in args.scenes] or suite_paths(ROOT / "scenes")
    if args.memory_child:
        _memory_child(args.quality, paths)
        return 0

    from compare import backend

    import drjit as dr

    mi = backend.mitsuba()
    print(
        f"{mi.variant()}, {dr.thread_count()} threads, quality {args.quality}, "
        f"median of {args.repeats} after a warm-up"
    )
    results, ok = [], True
    for path in paths:
        r = bench_scene(path, args.quality, args.repeats)
        results.append(r)
        print(f"{r['scene']} ({r['size'][0]}x{r['size'][1]}, {r['spp']} spp)")
        for row in r["rungs"]:
            print(
                f"  {row['rung']:<3} {row['ours_s'] * 1e3:9.1f} ms   limit {row['limit_s'] * 1e3:9.1f} ms"
                f"   ratio {row['ratio']:.3f} (target <= {row['target']}) "
                f"{'ok' if row['ok'] else 'MISSED'}"
            )
            ok &= row["ok"]
        ph = r["phong"]
        print(
            f"  Phong pass {ph['ours_s'] * 1e3:7.1f} ms   bare ray casts {ph['limit_s'] * 1e3:9.1f} ms"
            f"   ratio {ph['ratio']:.3f} (target <= {TARGET_PHONG}) "
            f"{'ok' if ph['ok'] else 'MISSED'}"
        )
        ok &= ph["ok"]
        print(
            f"  comparison {r['comparison_s']:.2f} s   limits {r['limits_s']:.2f} s + metrics "
            f"{r['metrics_s']:.2f} s   ratio {r['comparison_ratio']:.3f} "
            f"(target <= {TARGET_COMPARISON}) {'ok' if r['comparison_ok'] else 'MISSED'}"
        )
        ok &= r["comparison_ok"]
        print(
            f"  metrics    {r['metrics_s']:.2f} s   renders' limits {r['limits_s']:.2f} s   ratio "
            f"{r['metrics_ratio']:.3f} (target <= {TARGET_METRICS}) "
            f"{'ok' if r['metrics_ok'] else 'MISSED'}"
        )
        ok &= r["metrics_ok"]
    out = {"quality": args.quality, "scenes": results}
    if args.memory:
        proc = subprocess.run(
            [
                sys.executable,
                __file__,
                "--memory-child",
                "--quality",
                args.quality,
                *map(str, paths),
            ],
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            return 1
        m = json.loads(proc.stdout.strip().splitlines()[-1])
        print(
            f"whole suite at {args.quality}, one process, no cache: {m['seconds']:.1f} s, "
            f"peak resident memory {m['peak_gib']:.2f} GiB"
        )
        out["memory"] = m
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))
    print("all targets met" if ok else "TARGETS MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
