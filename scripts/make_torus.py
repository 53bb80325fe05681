"""Write scenes/meshes/torus.obj: a torus with per-vertex normals.

Major radius R (centre to tube centre), minor radius r, in the y = 0 plane
(y is up). Vertex normals are the analytic torus normals, so the mesh shades
smoothly; usage: python scripts/make_torus.py [R r n_major n_minor].
"""

import math
import sys
from pathlib import Path


def torus_obj(R=0.7, r=0.28, n_major=48, n_minor=24) -> str:
    lines = [f"# torus R={R} r={r}, {n_major} x {n_minor} quads as triangles, vertex normals"]
    normals = []
    for i in range(n_major):
        u = 2 * math.pi * i / n_major
        for j in range(n_minor):
            v = 2 * math.pi * j / n_minor
            n = (math.cos(v) * math.cos(u), math.sin(v), math.cos(v) * math.sin(u))
            c = (R * math.cos(u), 0.0, R * math.sin(u))
            lines.append("v %.6f %.6f %.6f" % tuple(c[k] + r * n[k] for k in range(3)))
            normals.append(n)
    lines += ["vn %.6f %.6f %.6f" % n for n in normals]
    idx = lambda i, j: (i % n_major) * n_minor + (j % n_minor) + 1  # noqa: E731
    for i in range(n_major):
        for j in range(n_minor):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            # counter-clockwise seen from outside: the geometric normal points out
            lines.append(f"f {a}//{a} {d}//{d} {c}//{c}")
            lines.append(f"f {a}//{a} {c}//{c} {b}//{b}")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    args = [float(a) for a in sys.argv[1:3]] + [int(a) for a in sys.argv[3:5]]
    out = Path(__file__).resolve().parent.parent / "scenes" / "meshes" / "torus.obj"
    out.write_text(torus_obj(*args))
    print(out)
