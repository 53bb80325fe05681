"""Speed of the three.js harness: one suite scene at 256 x 256, browser start included.

The suite's ``glossy_spheres`` (five spheres tessellated at the export's
default N = 256, 2 N (N / 2 - 1) triangles each, on a plane), its camera set
to 256 x 256, exported as glTF (:func:`compare.scene.export_gltf.write_export`),
then rendered ``--repeats`` times by :func:`compare.external.threejs.render`
with MeshPhongMaterial, each a cold start: Node.js, headless Chromium,
three.js's page, the glTF load, the shader compile, the render, the float
read-back and the EXR written. Printed: each run's wall time, the median,
and what the harness measured inside the page (load, render) for the last run;
then the same with one browser kept open (:class:`ThreejsHarness`), the time a
render costs once Chromium is up.

Target (issue 22): the cold render's median under 5 s on this machine's 2
cores. Exits 1 on a miss.

Run: ``.venv/bin/python benchmarks/bench_threejs.py [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

TARGET_S = 5.0
SIZE = 256
SCENE = ROOT / "scenes" / "glossy_spheres.toml"


def export_scene(folder: Path) -> Path:
    """The suite scene at SIZE x SIZE, exported to ``folder``; its .gltf path."""
    from compare.scene import parse_scene
    from compare.scene.export_gltf import write_export

    data = tomllib.loads(SCENE.read_text())
    data["camera"]["width"] = data["camera"]["height"] = SIZE
    scene = parse_scene(data, path=SCENE, name=SCENE.stem)
    return Path(write_export(scene, folder)[0])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)

    from compare.external.threejs import ThreejsHarness, render

    with tempfile.TemporaryDirectory(prefix="lc-bench-threejs-") as tmp:
        tmp = Path(tmp)
        gltf = export_scene(tmp / "export")
        print(
            f"scene: {SCENE.relative_to(ROOT)} at {SIZE} x {SIZE}, {gltf.name} "
            f"({gltf.with_suffix('.bin').stat().st_size / 2**20:.1f} MiB of buffers); "
            f"{os.cpu_count()} CPU cores"
        )
        cold = []
        for k in range(args.repeats):
            start = time.perf_counter()
            image = render(gltf, tmp / f"run{k}.exr", material="phong")
            cold.append(time.perf_counter() - start)
            print(f"  cold render {k + 1}: {cold[-1]:.2f} s")
        assert image.shape == (SIZE, SIZE, 3)
        with ThreejsHarness() as harness:
            warm = []
            for _ in range(args.repeats):
                start = time.perf_counter()
                result = harness.render(gltf, material="phong")
                warm.append(time.perf_counter() - start)
            info = result.info
        median = statistics.median(cold)
        print(
            f"cold (Node + Chromium start, load, compile, render, read-back, EXR): "
            f"median {median:.2f} s, min {min(cold):.2f} s, max {max(cold):.2f} s"
        )
        ms = info["ms"]
        start_ms = info["ready"]["ms"]
        print(
            f"warm (Chromium already up): median {statistics.median(warm):.2f} s; inside the page "
            f"(last warm render): glTF load {ms['load']:.0f} ms, set-up {ms['set_up']:.0f} ms, "
            f"shader compile {ms['compile']:.0f} ms, draw + read-back {ms['render_and_read']:.0f} ms"
        )
        print(
            f"start of the warm harness: Chromium launch {start_ms['launch']:.0f} ms, page with "
            f"three.js and the WebGL2 probe {start_ms['page']:.0f} ms ({info['ready']['renderer']})"
        )
        load = os.getloadavg()
        print(f"load average while measuring: {load[0]:.2f} (1 min), {load[1]:.2f} (5 min)")
    ok = median < TARGET_S
    print(f"target: cold median < {TARGET_S:g} s: {'met' if ok else 'MISSED'} ({median:.2f} s)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
