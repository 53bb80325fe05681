"""Many point lights: the Phong pass against Mitsuba's ``direct``, cold kernels.

For each light count (default 50, 500 and 2000), a scene is written as TOML
into a temporary folder: a diffuse sphere on a diffuse floor (ks = 0, so that
both renderers do the same work: a diffuse BRDF and a shadow ray per light)
under that many point lights spread over a ring above them, at 24 x 16 pixels
and 4 spp. Three renders of it are timed, each through the project's runner
(:func:`compare.render.passes.run_moment`, Mitsuba's ``moment`` around the
integrator), the Mitsuba ones on the scene compiled with Mitsuba's ``diffuse``:

``phong``    :func:`compare.render.phong.render_phong` (model ``phong``, hard
             shadows), the project's integrator;
``direct``   Mitsuba's ``direct`` with one emitter sample and no BSDF sample at
             spp x N samples per pixel (N the number of lights): the same N
             shadow rays and BSDF evaluations per pixel sample as the Phong
             pass, in a kernel that does not grow with N, plus N - 1 camera
             rays more per pixel sample than the Phong pass casts. The target's
             reference;
``direct_N`` Mitsuba's ``direct`` with ``emitter_samples`` = N (the issue's
             wording of the same work), for the counts up to ``--literal-max``
             (default 200) only: Mitsuba's ``direct`` unrolls its emitter
             samples in C++, so its kernel grows with N and, cold, takes
             3.4 s at 50 lights and 67 s at 200 (superlinear: an hour or more
             at 2000). Timing only: for point lights it leaves out the
             1 / emitter_samples weight (``mis = select(ds.delta, 1, ...)``), so
             its image is N times too bright.

"Cold kernels" here means: each measurement runs in a fresh Python process
whose Dr.Jit kernel cache is an empty temporary folder (``DRJIT_CACHE_DIR``),
so every kernel of the render is traced and compiled by LLVM inside the timed
region. The time is the render call alone (scene loading, compiling the
Mitsuba scene and the process start are not in it). The renders run
interleaved, repeat by repeat, so that load from elsewhere slows them alike;
the figures are medians over ``--repeats``. Each child also reports the
operation count of the largest kernel it launched (Dr.Jit's kernel
history), which shows whether a kernel grows with the number of lights.

Targets: at the largest count, phong / direct <= 2 (``direct_N`` is slower
than ``direct`` wherever both are measured, so this holds against it too); the
Phong kernel's operation count the same at every count (it must not grow
with the lights). Exits 1 when a target is missed.

Run: ``.venv/bin/python benchmarks/bench_lights.py [--repeats 3] [--counts 50,500,2000]
[--literal-max 200]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

TARGET_RATIO = 2.0
WIDTH, HEIGHT, SPP = 24, 16, 4


def scene_toml(count: int) -> str:
    """The benchmark scene with ``count`` point lights, as TOML (README "Scene format")."""
    lines = [
        f'name = "lights_{count}"',
        f'description = "A diffuse sphere on a diffuse floor under {count} point lights."',
        "",
        "[camera]",
        "origin = [0.0, 2.0, 4.0]",
        "target = [0.0, 0.5, 0.0]",
        "fov = 40",
        f"width = {WIDTH}",
        f"height = {HEIGHT}",
        "",
        "[render]",
        f"spp = {SPP}",
        "seed = 7",
        "",
        "[materials.floor]",
        "kd = [0.7, 0.6, 0.5]",
        "",
        "[materials.ball]",
        "kd = [0.6, 0.2, 0.1]",
        "",
        "[[shapes]]",
        'type = "rectangle"',
        'material = "floor"',
        "size = 8.0",
        "transform = [{ rotate = { axis = [1, 0, 0], angle = -90 } }]",
        "",
        "[[shapes]]",
        'type = "sphere"',
        'material = "ball"',
        "center = [0.0, 0.7, 0.0]",
        "radius = 0.7",
    ]
    total = 40.0  # W/sr over all the lights
    for i in range(count):
        a = 2.0 * math.pi * i / count  # a ring, heights on a short spiral
        x, z, y = 2.5 * math.cos(a), 2.5 * math.sin(a), 2.5 + 1.0 * (i % 7) / 7
        lines += [
            "",
            "[[lights]]",
            'type = "point"',
            f"position = [{x:.6f}, {y:.6f}, {z:.6f}]",
            f"intensity = {total / count:.6g}",
        ]
    return "\n".join(lines) + "\n"


def _child(which: str, path: str) -> None:
    """In a fresh process: load, compile, then time one render (traced and
    compiled cold); print its seconds and its largest kernel's size as JSON."""
    from compare import backend
    from compare.render.compile import compile_scene
    from compare.scene import load_scene

    backend.mitsuba()  # sets the variant (and libLLVM) first
    import drjit as dr

    scene = load_scene(Path(path))
    count = len(scene.lights)
    if which == "phong":
        from compare.render.phong import PhongOptions, render_phong

        compiled = compile_scene(scene, materials="phong", area_lights="area")

        def run():
            return render_phong(scene, PhongOptions("phong", "hard"), compiled=compiled).image
    else:
        from compare.render.passes import run_moment

        compiled = compile_scene(scene, materials="diffuse", area_lights="area")
        samples = count if which == "direct_N" else 1
        spp = scene.render.spp * (1 if which == "direct_N" else count)
        integrator = {"type": "direct", "emitter_samples": samples, "bsdf_samples": 0}

        def run():
            return (
                run_moment(compiled.mi_scene, integrator, spp=spp, seed=scene.render.seed)
                .render({})
                .image
            )

    dr.set_flag(dr.JitFlag.KernelHistory, True)
    start = time.perf_counter()
    image = run()
    seconds = time.perf_counter() - start
    kernels = [k for k in dr.kernel_history() if k.get("type") == dr.KernelType.JIT]
    ops = max((int(k.get("operation_count") or 0) for k in kernels), default=0)
    print(
        json.dumps(
            {
                "seconds": seconds,
                "ops": ops,
                "kernels": len(kernels),
                "cache_hits": sum(int(k.get("cache_hit") or 0) for k in kernels),
                "mean": float(image.mean()),
            }
        )
    )


def measure(which: str, path: Path) -> dict:
    """One cold measurement: a fresh process with an empty kernel cache."""
    with tempfile.TemporaryDirectory(prefix="drjit-cold-") as cache:
        env = dict(os.environ, DRJIT_CACHE_DIR=cache)
        proc = subprocess.run(
            [sys.executable, __file__, "--child", which, str(path)],
            capture_output=True,
            text=True,
            cwd=ROOT,
            env=env,
        )
    if proc.returncode != 0:
        raise RuntimeError(f"{which} on {path.name} failed:\n{proc.stderr[-4000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--counts", default="50,500,2000", help="light counts, comma-separated")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument(
        "--literal-max",
        type=int,
        default=200,
        help="time direct with emitter_samples = N up to this many lights",
    )
    p.add_argument("--json", help="also write the figures to this file")
    p.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        _child(*args.child)
        return 0
    counts = [int(c) for c in args.counts.split(",")]
    print(
        f"{WIDTH}x{HEIGHT}, {SPP} spp, cold kernels (each render in a fresh process with an "
        f"empty DRJIT_CACHE_DIR: traced and LLVM-compiled inside the timed render call), "
        f"median of {args.repeats}, interleaved"
    )
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-lights-") as tmp:
        for count in counts:
            path = Path(tmp) / f"lights_{count}.toml"
            path.write_text(scene_toml(count))
            runs = {"phong": [], "direct": []}
            if count <= args.literal_max:
                runs["direct_N"] = []
            for _ in range(args.repeats):
                for which in runs:
                    runs[which].append(measure(which, path))
            row = {"lights": count}
            for which, rs in runs.items():
                row[which + "_s"] = statistics.median(r["seconds"] for r in rs)
                row[which + "_all_s"] = [round(r["seconds"], 3) for r in rs]
                row[which + "_ops"] = max(r["ops"] for r in rs)
                row[which + "_mean"] = rs[0]["mean"]
            row["ratio"] = row["phong_s"] / row["direct_s"]
            rows.append(row)
            line = (
                f"  {count:5d} lights: phong {row['phong_s']:7.2f} s ({row['phong_ops']:6d} ops)"
                f"   direct at {SPP}x{count} spp {row['direct_s']:7.2f} s "
                f"({row['direct_ops']:6d} ops)   phong / direct {row['ratio']:.2f}"
            )
            if "direct_N_s" in row:
                line += (
                    f"   direct, emitter_samples={count}: {row['direct_N_s']:.2f} s "
                    f"({row['direct_N_ops']} ops), phong / that "
                    f"{row['phong_s'] / row['direct_N_s']:.2f}"
                )
            print(line, flush=True)
    last = rows[-1]
    ok_ratio = last["ratio"] <= TARGET_RATIO
    ops = {r["phong_ops"] for r in rows}
    ok_ops = len(ops) == 1
    print(
        f"  {last['lights']} lights: phong / direct = {last['ratio']:.2f} (target <= "
        f"{TARGET_RATIO}) {'ok' if ok_ratio else 'MISSED'}"
    )
    print(
        f"  Phong kernel size over the counts: {sorted(ops)} operations "
        f"({'constant: ok' if ok_ops else 'grows with the lights: MISSED'})"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0 if ok_ratio and ok_ops else 1


if __name__ == "__main__":
    sys.exit(main())
