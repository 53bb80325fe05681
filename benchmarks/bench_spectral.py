"""The cost of rung R4 (spectral) against R3 (RGB) at the same spp and resolution.

On ``scenes/colorchecker_fluorescent.toml`` (and the D65 chart), in one
process: the median of ``--repeats`` interleaved renders of R3 (Mitsuba's
``llvm_ad_rgb``, the scene compiled with RGB colours) and R4 (the spectral
variant, the scene compiled with its spectra, inside
:func:`compare.backend.spectral`), each compiled and rendered through
``moment`` with the scene's spp and seed, after a warm-up round. The two
``mi.set_variant`` calls around R4 (into the spectral variant and back) cost
a fixed ~60 ms each on this machine whatever the render's size; they are
timed and printed apart. Target: R4 / R3 <= 2 on the fluorescent chart
(issue "Spectra"); exits 1 when missed.

Run: ``.venv/bin/python benchmarks/bench_spectral.py [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

TARGET = 2.0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args(argv)
    from compare import backend
    from compare.render.compile import compile_scene
    from compare.render.ladder import RUNGS
    from compare.render.passes import run_moment
    from compare.scene import load_scene

    ok = True
    rung = {r.name: r for r in RUNGS}["R3"]
    for name in ("colorchecker_fluorescent", "colorchecker_d65"):
        scene = load_scene(ROOT / "scenes" / f"{name}.toml")
        integrator = rung.integrator_dict(scene)

        def render(spectral):
            c = compile_scene(scene, materials="physical", spectral=spectral)
            run_moment(c.mi_scene, integrator, spp=scene.render.spp, seed=scene.render.seed)

        times = {"R3": [], "R4": [], "switch": []}
        for repeat in range(args.repeats + 1):  # the first round warms the kernels up
            start = time.perf_counter()
            render(False)
            r3 = time.perf_counter() - start
            start = time.perf_counter()
            with backend.spectral():
                inside = time.perf_counter()
                render(True)
                r4 = time.perf_counter() - inside
            switch = time.perf_counter() - start - r4
            if repeat:
                times["R3"].append(r3), times["R4"].append(r4), times["switch"].append(switch)
        r3, r4, sw = (statistics.median(times[k]) for k in ("R3", "R4", "switch"))
        ratio = r4 / r3
        good = ratio <= TARGET or name != "colorchecker_fluorescent"
        ok &= good
        print(
            f"{name}: {scene.camera.width}x{scene.camera.height}, {scene.render.spp} spp, median of "
            f"{args.repeats}: R3 {r3 * 1e3:.0f} ms, R4 {r4 * 1e3:.0f} ms (compile and render), "
            f"R4 / R3 = {ratio:.2f}"
            + (
                f" (target <= {TARGET:g}) {'ok' if good else 'MISSED'}"
                if name == "colorchecker_fluorescent"
                else ""
            )
            + f"; the two variant switches around R4 add {sw * 1e3:.0f} ms (once per R4 "
            "render, whatever its size)"
        )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
