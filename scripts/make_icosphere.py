"""Write scenes/meshes/icosphere.obj: a unit icosphere with vertex normals.

An icosahedron (12 vertices, 20 faces) whose faces are split into four
``SUBDIVISIONS`` times, the new vertices pushed onto the unit sphere; every
vertex normal is its position (the sphere's exact normal). 2 subdivisions:
162 vertices, 320 faces. Faces are wound counter-clockwise seen from outside.

    python scripts/make_icosphere.py [OUT.obj] [--subdivisions N]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

SUBDIVISIONS = 2
DEFAULT_OUT = Path(__file__).resolve().parent.parent / "scenes" / "meshes" / "icosphere.obj"


def icosphere(subdivisions: int = SUBDIVISIONS):
    """(vertices, faces): unit-length vertex positions and 0-based triangles."""
    t = (1.0 + math.sqrt(5.0)) / 2.0
    raw = [
        (-1, t, 0),
        (1, t, 0),
        (-1, -t, 0),
        (1, -t, 0),
        (0, -1, t),
        (0, 1, t),
        (0, -1, -t),
        (0, 1, -t),
        (t, 0, -1),
        (t, 0, 1),
        (-t, 0, -1),
        (-t, 0, 1),
    ]
    verts = [_unit(v) for v in raw]
    faces = [
        (0, 11, 5),
        (0, 5, 1),
        (0, 1, 7),
        (0, 7, 10),
        (0, 10, 11),
        (1, 5, 9),
        (5, 11, 4),
        (11, 10, 2),
        (10, 7, 6),
        (7, 1, 8),
        (3, 9, 4),
        (3, 4, 2),
        (3, 2, 6),
        (3, 6, 8),
        (3, 8, 9),
        (4, 9, 5),
        (2, 4, 11),
        (6, 2, 10),
        (8, 6, 7),
        (9, 8, 1),
    ]
    for _ in range(subdivisions):
        cache = {}

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                pa, pb = verts[a], verts[b]
                verts.append(_unit(tuple((x + y) / 2 for x, y in zip(pa, pb))))
                cache[key] = len(verts) - 1
            return cache[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return verts, faces


def _unit(v):
    n = math.sqrt(sum(x * x for x in v))
    return tuple(x / n for x in v)


def write_obj(path: Path, verts, faces) -> None:
    lines = [f"# icosphere: {len(verts)} vertices, {len(faces)} faces (scripts/make_icosphere.py)"]
    lines += [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in verts]
    lines += [f"vn {x:.9f} {y:.9f} {z:.9f}" for x, y, z in verts]
    lines += [f"f {a + 1}//{a + 1} {b + 1}//{b + 1} {c + 1}//{c + 1}" for a, b, c in faces]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--subdivisions", type=int, default=SUBDIVISIONS)
    args = ap.parse_args()
    verts, faces = icosphere(args.subdivisions)
    write_obj(args.out, verts, faces)
    print(f"{args.out}: {len(verts)} vertices, {len(faces)} faces")


if __name__ == "__main__":
    main()
