"""Importing and previewing a million-triangle mesh (issue 11, "Scale").

Writes a tessellated sphere of about a million triangles as an OBJ (``v``,
``vn``, ``f v//vn``, 96 bytes a line at most) and as a binary PLY referenced
from a Mitsuba XML scene, into a temporary folder; then, each in a fresh
process (so that the peak resident memory is that one job's), for each
format: ``check`` (the import and every validation), and a Phong preview
render of the imported scene at 160 x 120, 4 spp. Prints seconds and peak
RSS (``resource.getrusage``, KiB -> GiB) per job; the targets: every job
under 60 s and 4 GiB on this 2-core machine; exits 1 when one is missed.

Run: ``.venv/bin/python benchmarks/bench_import.py [--triangles 1000000]``.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

TARGET_SECONDS = 60.0
TARGET_GIB = 4.0


def sphere(triangles: int):
    """(positions (V, 3), normals (V, 3), faces (F, 3) 0-based): a UV sphere of
    about ``triangles`` triangles, radius 1 (vectorised, no Python loop)."""
    n = max(4, int(math.sqrt(triangles / 2)))
    th = np.linspace(0.0, math.pi, n + 1)
    ph = np.linspace(0.0, 2 * math.pi, n + 1)
    t, p = np.meshgrid(th, ph, indexing="ij")
    pos = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    b, c, d = a + 1, a + n + 1, a + n + 2
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([b, d, c], 1)])
    return pos.astype(np.float32), pos.astype(np.float32), faces


def write_scenes(folder: Path, triangles: int) -> dict:
    from compare.scene.export import write_ply
    from compare.scene.imported import MeshArrays

    pos, nrm, faces = sphere(triangles)
    obj = folder / "big" / "big.obj"
    obj.parent.mkdir(parents=True)
    with open(obj, "w") as f:
        f.write("# a tessellated sphere\n")
        np.savetxt(f, pos, fmt="v %.6f %.6f %.6f")
        np.savetxt(f, nrm, fmt="vn %.6f %.6f %.6f")
        k = faces + 1
        np.savetxt(
            f,
            np.stack([k[:, 0], k[:, 0], k[:, 1], k[:, 1], k[:, 2], k[:, 2]], 1),
            fmt="f %d//%d %d//%d %d//%d",
        )
    (obj.parent / "big.overlay.toml").write_text(
        'description = "a million triangles"\n[camera]\norigin = [0, 1, 3.5]\ntarget = [0, 0, 0]\n'
        "fov = 40\nwidth = 160\nheight = 120\n[render]\nspp = 4\n"
    )
    xml = folder / "bigxml" / "bigxml.xml"
    (xml.parent / "meshes").mkdir(parents=True)
    write_ply(xml.parent / "meshes" / "big.ply", MeshArrays(pos, faces.astype(np.uint32), nrm))
    xml.write_text("""<scene version="3.0.0">
  <sensor type="perspective"><float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0, 1, 3.5" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
    <film type="hdrfilm"><integer name="width" value="160"/><integer name="height" value="120"/>
      <rfilter type="box"/></film></sensor>
  <shape type="ply"><string name="filename" value="meshes/big.ply"/>
    <bsdf type="diffuse"/></shape>
  <emitter type="point"><point name="position" x="1" y="3" z="2"/><rgb name="intensity" value="10"/></emitter>
</scene>""")
    return {
        "obj": obj,
        "xml": xml,
        "triangles": int(len(faces)),
        "obj_mb": obj.stat().st_size / 1e6,
    }


def _child(job: str, path: str):
    """In the subprocess: one job, then its seconds and peak RSS as JSON."""
    start = time.perf_counter()
    if job == "check":
        from compare.scene import load_scene

        load_scene(path)
    else:
        from compare.render.phong import PhongOptions, render_phong
        from compare.scene import load_scene

        render_phong(load_scene(path), PhongOptions(), spp=4)
    seconds = time.perf_counter() - start
    print(
        json.dumps(
            {
                "seconds": seconds,
                "peak_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20,
            }
        )
    )


def run(job: str, path: Path) -> dict:
    proc = subprocess.run(
        [sys.executable, __file__, "--child", job, str(path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"{job} {path} failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--triangles", type=int, default=1_000_000)
    p.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        _child(*args.child)
        return 0
    ok = True
    with tempfile.TemporaryDirectory(prefix="lc-bench-import-") as tmp:
        scenes = write_scenes(Path(tmp), args.triangles)
        print(f"{scenes['triangles']:,} triangles; OBJ {scenes['obj_mb']:.0f} MB")
        for fmt in ("obj", "xml"):
            for job in ("check", "preview"):
                r = run(job, scenes[fmt])
                good = r["seconds"] <= TARGET_SECONDS and r["peak_gib"] <= TARGET_GIB
                ok &= good
                print(
                    f"  {fmt:<4} {job:<8} {r['seconds']:7.2f} s   peak RSS {r['peak_gib']:.2f} GiB   "
                    f"{'ok' if good else 'MISSED'} (targets {TARGET_SECONDS:g} s, {TARGET_GIB:g} GiB)"
                )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
