"""Write scenes/metal_lamp/meshes/lamp_panel.obj: a curved light panel.

A strip of a cylinder of radius ``RADIUS`` about the z axis, spanning
``ARC`` degrees centred on +y (its highest line), ``SEGMENTS`` facets around
and one along z (length ``LENGTH``). The facets are wound so that their
normals point toward the cylinder's axis: hung over a scene, the panel
emits downward and inward, a different direction per facet (the ``center``
strategy gives it one lobe per facet). No vertex normals (flat facets).

    python scripts/make_lamp_panel.py [OUT.obj]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

RADIUS, ARC, SEGMENTS, LENGTH = 0.8, 100.0, 6, 0.6
DEFAULT_OUT = (
    Path(__file__).resolve().parent.parent / "scenes" / "metal_lamp" / "meshes" / "lamp_panel.obj"
)


def panel():
    """(vertices, faces): positions (m) and 0-based triangles, normals toward the axis."""
    verts = []
    for i in range(SEGMENTS + 1):
        a = math.radians(90.0 - ARC / 2 + ARC * i / SEGMENTS)
        x, y = RADIUS * math.cos(a), RADIUS * math.sin(a)
        verts += [(x, y, -LENGTH / 2), (x, y, LENGTH / 2)]
    faces = []
    for i in range(SEGMENTS):
        a, b, c, d = 2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3
        faces += [(a, b, d), (a, d, c)]  # counter-clockwise seen from the axis
    return verts, faces


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", nargs="?", default=str(DEFAULT_OUT))
    out = Path(p.parse_args(argv).out)
    verts, faces = panel()
    lines = ["# curved light panel, written by scripts/make_lamp_panel.py"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in verts]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print(f"{out}: {len(verts)} vertices, {len(faces)} triangles")


if __name__ == "__main__":
    main()
