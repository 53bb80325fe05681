"""Write scenes/obj_table/: an OBJ + MTL scene as modelling tools write them.

``obj_table.obj``: a checkered floor (``map_Kd`` ``textures/checker.png``,
texture coordinates), a table (a top and four legs, one group, polygons of 4
vertices), a glass tumbler on it (an open cylinder of 24 facets, ``d 0.35``, ``illum
4``: the MTL specification's dissolve, transmission 0.65 without refraction;
its ``Ni 1.5`` is unused), a red box (negative, relative face indices,
as exporters write per-object blocks) and a ceiling light panel (``Ke``),
all faces wound counter-clockwise seen from outside. ``obj_table.mtl``: the
materials with ``Kd Ka Ks Ns Ke d Ni illum``. ``textures/checker.png``: an
8 x 8 sRGB checker. The camera, render settings and an ambient term are in
``obj_table.overlay.toml`` (OBJ has none).

    python scripts/make_obj_table.py [OUT_DIR]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

DEFAULT_OUT = Path(__file__).resolve().parent.parent / "scenes" / "obj_table"


def _box(lo, hi):
    """8 corners and 6 outward quads (1-based, relative to the first corner)."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = [
        (x0, y0, z0),
        (x1, y0, z0),
        (x1, y1, z0),
        (x0, y1, z0),
        (x0, y0, z1),
        (x1, y0, z1),
        (x1, y1, z1),
        (x0, y1, z1),
    ]
    q = [(1, 4, 3, 2), (5, 6, 7, 8), (1, 2, 6, 5), (4, 8, 7, 3), (1, 5, 8, 4), (2, 3, 7, 6)]
    return v, q


def write(out: Path):
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# obj_table: written by scripts/make_obj_table.py", "mtllib obj_table.mtl"]
    n = 0

    def block(name, material, verts, faces, *, relative=False, uvs=None):
        nonlocal n
        lines.append(f"o {name}")
        lines.extend(f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in verts)
        if uvs:
            lines.extend(f"vt {u:.6f} {v:.6f}" for u, v in uvs)
        lines.append(f"usemtl {material}")
        for f in faces:
            if relative:  # -1 is the last vertex written so far
                idx = [str(i - 1 - len(verts)) for i in f]
            else:
                idx = [str(n + i) for i in f]
            if uvs:
                idx = [f"{i}/{i}" for i in idx]
            lines.append("f " + " ".join(idx))
        n += len(verts)

    # the floor: a 4 m square with the checker repeated 4 times (uv 0..4)
    block(
        "floor",
        "checker",
        [(-2, 0, 2), (2, 0, 2), (2, 0, -2), (-2, 0, -2)],
        [(1, 2, 3, 4)],
        relative=True,
        uvs=[(0, 0), (4, 0), (4, 4), (0, 4)],
    )
    lines.append("g table")
    tv, tq = _box((-0.7, 0.7, -0.45), (0.7, 0.76, 0.45))
    block("table_top", "wood", tv, tq)
    for sx in (-1, 1):
        for sz in (-1, 1):
            lv, lq = _box(
                (sx * 0.62 - 0.04, 0.0, sz * 0.37 - 0.04), (sx * 0.62 + 0.04, 0.7, sz * 0.37 + 0.04)
            )
            block(f"leg_{sx}_{sz}", "wood", lv, lq)
    # a tumbler: an open cylinder (side walls only) of radius 0.09, height 0.22
    k, r, h, cx, cz = 24, 0.09, 0.22, 0.25, 0.05
    cv = []
    for i in range(k):
        a = 2 * math.pi * i / k
        cv += [
            (cx + r * math.cos(a), 0.76, cz + r * math.sin(a)),
            (cx + r * math.cos(a), 0.76 + h, cz + r * math.sin(a)),
        ]
    cf = [
        (2 * i + 1, 2 * ((i + 1) % k) + 1, 2 * ((i + 1) % k) + 2, 2 * i + 2)[::-1] for i in range(k)
    ]
    block("tumbler", "glass", cv, cf)
    bv, bq = _box((-0.45, 0.76, -0.2), (-0.15, 0.96, 0.1))
    block("red_box", "red", bv, bq, relative=True)
    # the light: a 0.8 x 0.5 panel at y = 2.4 facing down
    block(
        "light",
        "lamp",
        [(-0.4, 2.4, -0.25), (0.4, 2.4, -0.25), (0.4, 2.4, 0.25), (-0.4, 2.4, 0.25)],
        [(1, 2, 3, 4)],
    )
    (out / "obj_table.obj").write_text("\n".join(lines) + "\n")

    (
        out / "obj_table.mtl"
    ).write_text("""# obj_table materials (Kd Ka Ks Ns as the lecture's Phong coefficients)
newmtl checker
Kd 1.000000 1.000000 1.000000
Ka 0.000000 0.000000 0.000000
Ks 0.000000 0.000000 0.000000
Ns 1.000000
illum 1
map_Kd textures/checker.png

newmtl wood
Kd 0.420000 0.260000 0.140000
Ka 0.420000 0.260000 0.140000
Ks 0.150000 0.150000 0.150000
Ns 30.000000
illum 2

newmtl red
Kd 0.650000 0.080000 0.060000
Ka 0.650000 0.080000 0.060000
Ks 0.300000 0.300000 0.300000
Ns 120.000000
illum 2

newmtl glass
Kd 0.050000 0.060000 0.060000
Ks 0.400000 0.400000 0.400000
Ns 800.000000
d 0.350000
Ni 1.500000
illum 4

newmtl lamp
Kd 0.000000 0.000000 0.000000
Ke 9.000000 8.500000 7.800000
illum 1
""")
    from PIL import Image

    (out / "textures").mkdir(exist_ok=True)
    cells = [
        [(220, 214, 200) if (i + j) % 2 == 0 else (60, 70, 90) for i in range(8)] for j in range(8)
    ]
    img = Image.new("RGB", (8, 8))
    img.putdata([c for row in cells for c in row])
    img.save(out / "textures" / "checker.png")
    print(f"{out}: obj_table.obj ({n} vertices), obj_table.mtl, textures/checker.png")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", nargs="?", default=str(DEFAULT_OUT))
    write(Path(p.parse_args(argv).out))


if __name__ == "__main__":
    main()
