"""Speed and memory of the Phong renderer against Mitsuba on the same scene.

At 512 x 512, 4 spp, a sphere on a plane under one point light, in one
process, after a warm-up (kernels compiled and cached), the median of
``--repeats`` interleaved runs of three integrators, each inside Mitsuba's
``moment`` integrator (so each delivers the same per-pixel first and second
moments), on the same compiled scene and seed, its output delivered to numpy:

``phong``   :func:`compare.render.phong.render_phong` (model phong, hard
            shadows): the project's integrator through the project's runner;
``direct``  Mitsuba's ``direct`` integrator (emitter_samples=1,
            bsdf_samples=0), Mitsuba alone (the integrator's ``render``);
``rays``    the bare ray casts: an integrator that only intersects the camera
            ray and casts one shadow ray toward the light, returning the
            visibility (Mitsuba alone, like ``direct``).

Targets (docs/design.md#speed-class-of-the-phong-renderer puts the Phong
renderer in the speed class of ``direct``):
phong / direct <= 1.25, phong / rays <= 1.3. Then transparency on the suite's
``glass_sphere`` at 256 x 192, 16 spp: the classic model in ``refract`` mode
(depth 4) against the same render in ``opaque`` mode (issue 12's target:
refract / opaque <= 3), ``alpha`` mode beside it. Then the peak resident memory of
a 2048 x 2048, 64 spp Phong render, measured in a fresh subprocess with
``resource.getrusage`` (target < 4 GiB). Exits 1 when a target is missed.

Run: ``.venv/bin/python benchmarks/bench_phong.py [--repeats 9] [--no-memory]``.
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

TARGET_DIRECT = 1.25
TARGET_RAYS = 1.3
TARGET_MEMORY_GIB = 4.0
TARGET_REFRACT = 3.0


def bench_scene(width=512, height=512, spp=4):
    """The benchmark scene: a sphere on a plane, one point light."""
    from compare.scene import parse_scene

    return parse_scene(
        {
            "name": "bench_sphere_plane",
            "description": "A glossy sphere on a diffuse plane under one point light.",
            "camera": {
                "origin": [0.0, 2.0, 4.0],
                "target": [0.0, 0.5, 0.0],
                "fov": 40,
                "width": width,
                "height": height,
            },
            "render": {"spp": spp, "seed": 0},
            "materials": {
                "floor": {"kd": [0.7, 0.6, 0.5]},
                "ball": {"kd": [0.6, 0.2, 0.1], "ks": 0.3, "shininess": 20},
            },
            "shapes": [
                {
                    "type": "rectangle",
                    "material": "floor",
                    "size": 8.0,
                    "transform": [{"rotate": {"axis": [1, 0, 0], "angle": -90}}],
                },
                {"type": "sphere", "material": "ball", "center": [0, 0.7, 0], "radius": 0.7},
            ],
            "lights": [{"type": "point", "position": [1.5, 3.0, 1.0], "intensity": 8.0}],
        }
    )


def rays_integrator(mi, dr, light_position):
    """The bare ray casts as a Mitsuba integrator: camera ray, one shadow ray."""

    class Rays(mi.SamplingIntegrator):
        def sample(self, scene, sampler, ray, medium=None, active=True):
            si = scene.ray_intersect(ray, mi.RayFlags.All, True, active)
            valid = si.is_valid()
            seen = valid & ~scene.ray_test(si.spawn_ray_to(mi.Point3f(light_position)), valid)
            return mi.Color3f(dr.select(seen, 1.0, 0.0)), valid, []

    return Rays(mi.Properties())


def timed(fns: dict, repeats: int) -> dict:
    """Median wall time (s) of each callable; runs interleaved round-robin after
    two warm-up rounds (kernels traced, compiled and cached), so that a burst
    of load from elsewhere slows all of them alike."""
    for _ in range(2):
        for fn in fns.values():
            fn()
    times = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return times


def speed(repeats: int) -> dict:
    import numpy as np

    from compare.backend import require_vectorized
    from compare.render.compile import compile_scene
    from compare.render.phong import PhongOptions, render_phong

    mi = require_vectorized("the benchmark")
    import drjit as dr

    scene = bench_scene()
    compiled = compile_scene(scene, materials="phong", area_lights="area")
    options = PhongOptions(model="phong", shadows="hard")
    direct = mi.load_dict(
        {"type": "moment", "nested": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}}
    )
    rays = mi.load_dict(
        {"type": "moment", "nested": rays_integrator(mi, dr, scene.lights[0].position)}
    )
    spp, seed = 4, 5

    def run_phong():
        return render_phong(scene, options, spp=spp, seed=seed, compiled=compiled).image

    def run_direct():
        return np.asarray(direct.render(compiled.mi_scene, 0, seed, spp))

    def run_rays():
        return np.asarray(rays.render(compiled.mi_scene, 0, seed, spp))

    out = {
        "variant": mi.variant(),
        "threads": dr.thread_count(),
        "size": [scene.camera.width, scene.camera.height],
        "spp": spp,
    }
    times = timed({"phong": run_phong, "direct": run_direct, "rays": run_rays}, repeats)
    for name, ts in times.items():
        out[name + "_ms"] = statistics.median(ts) * 1e3
        out[name + "_all_ms"] = [round(t * 1e3, 2) for t in ts]
    out["phong_over_direct"] = out["phong_ms"] / out["direct_ms"]
    out["phong_over_rays"] = out["phong_ms"] / out["rays_ms"]
    return out


def transparency(repeats: int) -> dict:
    """Median times of the glass_sphere scene's Phong render in the three
    transparency modes (same compile, seed, spp), and refract / opaque."""
    from dataclasses import replace

    from compare.render.compile import compile_scene
    from compare.render.phong import PhongOptions, render_phong
    from compare.scene import load_scene

    scene = load_scene(ROOT / "scenes" / "glass_sphere.toml")
    scene = replace(scene, camera=replace(scene.camera, width=256, height=192))
    compiled = compile_scene(scene, materials="phong", area_lights="area")

    def run(mode):
        options = PhongOptions("phong", "hard", "center", "scene", transparency=mode, depth=4)
        return lambda: render_phong(scene, options, spp=16, seed=3, compiled=compiled).image

    times = timed({m: run(m) for m in ("opaque", "alpha", "refract")}, repeats)
    out = {m + "_ms": statistics.median(ts) * 1e3 for m, ts in times.items()}
    out["refract_over_opaque"] = out["refract_ms"] / out["opaque_ms"]
    out["alpha_over_opaque"] = out["alpha_ms"] / out["opaque_ms"]
    return out


def _memory_child(width, height, spp):
    """Run in the subprocess: one big render, then report the peak RSS."""
    from compare.render.phong import PhongOptions, render_phong

    scene = bench_scene(width, height, spp)
    start = time.perf_counter()
    render = render_phong(scene, PhongOptions(model="phong", shadows="hard"), spp=spp, seed=1)
    seconds = time.perf_counter() - start
    peak_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    print(
        json.dumps(
            {
                "peak_gib": peak_kib / 2**20,
                "seconds": seconds,
                "passes": render.settings["passes"],
                "finite": bool(__import__("numpy").isfinite(render.image).all()),
            }
        )
    )


def memory(width=2048, height=2048, spp=64) -> dict:
    proc = subprocess.run(
        [sys.executable, __file__, "--memory-child", f"{width},{height},{spp}"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"memory run failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1]) | {"size": [width, height], "spp": spp}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=9)
    p.add_argument("--no-memory", action="store_true")
    p.add_argument("--json", help="also write the figures to this file")
    p.add_argument("--memory-child", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.memory_child:
        _memory_child(*map(int, args.memory_child.split(",")))
        return 0

    s = speed(args.repeats)
    print(
        f"{s['variant']}, {s['threads']} threads, {s['size'][0]}x{s['size'][1]}, {s['spp']} spp, "
        f"median of {args.repeats}"
    )
    print(f"  phong  (phong, hard shadows) {s['phong_ms']:8.2f} ms")
    print(f"  direct (Mitsuba, in moment)  {s['direct_ms']:8.2f} ms")
    print(f"  rays   (camera + shadow)     {s['rays_ms']:8.2f} ms")
    ok1 = s["phong_over_direct"] <= TARGET_DIRECT
    ok2 = s["phong_over_rays"] <= TARGET_RAYS
    print(
        f"  phong / direct = {s['phong_over_direct']:.3f} (target <= {TARGET_DIRECT}) "
        f"{'ok' if ok1 else 'MISSED'}"
    )
    print(
        f"  phong / rays   = {s['phong_over_rays']:.3f} (target <= {TARGET_RAYS}) "
        f"{'ok' if ok2 else 'MISSED'}"
    )
    t = transparency(args.repeats)
    ok4 = t["refract_over_opaque"] <= TARGET_REFRACT
    print(
        f"  glass_sphere 256x192, 16 spp: opaque {t['opaque_ms']:.1f} ms, alpha {t['alpha_ms']:.1f} ms, "
        f"refract (depth 4) {t['refract_ms']:.1f} ms"
    )
    print(
        f"  refract / opaque = {t['refract_over_opaque']:.3f} (target <= {TARGET_REFRACT}) "
        f"{'ok' if ok4 else 'MISSED'}; alpha / opaque = {t['alpha_over_opaque']:.3f}"
    )
    result = {"speed": s, "transparency": t}
    ok3 = True
    if not args.no_memory:
        m = memory()
        ok3 = m["peak_gib"] < TARGET_MEMORY_GIB
        print(
            f"  peak RSS, {m['size'][0]}x{m['size'][1]} at {m['spp']} spp: {m['peak_gib']:.2f} GiB "
            f"(target < {TARGET_MEMORY_GIB} GiB) {'ok' if ok3 else 'MISSED'}; "
            f"{m['seconds']:.1f} s, {m['passes']} passes"
        )
        result["memory"] = m
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    return 0 if (ok1 and ok2 and ok3 and ok4) else 1


if __name__ == "__main__":
    sys.exit(main())
