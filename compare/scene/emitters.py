"""Area-light geometry and the two ways the Phong renderer turns an area light
into point lights (docs/design.md#area-lights):

- ``center``: one point light at the centroid with the cosine lobe
  I(w) = Le A max(0, ne.w) (rectangle, disk: one-sided), or the isotropic
  I = Le pi R^2 of a sphere;
- ``samples:N``: N stratified points over the emitter, each a lobe of
  Le (A / N) max(0, ne.w) with ne the emitter's normal at that point, which
  converges to the exact direct light as N grows.

Any mesh (and a cube, which Mitsuba makes of 12 triangles) may emit too.
Its triangles' lobes summed, I(w) = Le sum_i A_i max(0, n_i.w), are what
``center`` puts at the mesh's area-weighted centroid: the triangles are
grouped by normal (one group per distinct normal, at most
:data:`MAX_LOBES` groups, merged by direction beyond that), each group one
cosine lobe Le A_g max(0, n_g.w) with n_g its area-weighted mean normal;
a planar mesh is one exact lobe, a cube six. Each lobe's point sits
CENTER_OFFSET sqrt(A) in front of the centroid along n_g. Rung R0's proxy is
a tiny emitter per lobe at the same point (:mod:`compare.render.compile`).
The centroid of a closed mesh lies inside it: shadow rays toward those
points do not stop at the mesh's own black shell (both renderers).
``samples:N`` on a mesh: N points spread over its triangles by area
(stratified in the area CDF), each Le (A / N) max(0, n_i.w) just in front
of its triangle.

All positions are world space; ``ne`` is the emitter's outward unit normal
(the side that emits). Arrays are numpy float64.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from compare.scene.assets import mesh_buffers
from compare.scene.model import Shape

__all__ = [
    "EmitterGeometry",
    "emitter_geometry",
    "stratified_points",
    "center_lobes",
    "parse_strategy",
    "center_point",
    "MAX_STRATEGY_SAMPLES",
    "EMITTER_SHAPES",
    "CENTER_OFFSET",
    "MAX_LOBES",
    "triangles",
    "TRIANGLE_EMITTERS",
    "CYLINDER_FACETS",
]

#: Shapes an area light may have.
EMITTER_SHAPES = ("rectangle", "disk", "sphere", "mesh", "cube", "cylinder")
#: Emitters made of triangles (their ``center`` is a set of lobes).
TRIANGLE_EMITTERS = ("mesh", "cube", "cylinder")
#: A cylinder light's ``center`` lobes and ``samples:N`` points come from its
#: side (Mitsuba's cylinder has no caps) cut into this many flat facets; the
#: path-traced rungs render the true cylinder.
CYLINDER_FACETS = 64
#: The most cosine lobes ``center`` gives one triangle emitter.
MAX_LOBES = 32

_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0

#: The ``center`` point light sits this fraction of sqrt(A) in front of a flat
#: emitter's centroid, so that rung R0's tiny proxy emitter there is not
#: coplanar with the black original (both renderers use this one point).
CENTER_OFFSET = 1e-4


@dataclass(frozen=True)
class EmitterGeometry:
    """``centroid`` (3,), ``normal`` (3,) unit (None for a sphere and a
    triangle emitter), ``area`` m^2, ``radius`` (sphere only), ``kind`` the
    shape type; a triangle emitter's ``lobes``: ((unit normal (3,), area), ...)."""

    kind: str
    centroid: np.ndarray
    normal: np.ndarray | None
    area: float
    radius: float | None = None
    lobes: tuple = ()


def center_point(geo: EmitterGeometry) -> np.ndarray:
    """Where the ``center`` strategy puts an area light's point light (world):
    the centroid, nudged by CENTER_OFFSET sqrt(A) along a flat emitter's normal."""
    if geo.normal is None:
        return geo.centroid.copy()
    return geo.centroid + geo.normal * CENTER_OFFSET * math.sqrt(geo.area)


def _linear_part(shape: Shape):
    m = shape.to_world()
    return m[:3, :3], m[:3, 3]


def emitter_geometry(shape: Shape) -> EmitterGeometry:
    """Centroid, emitting normal and area of an emitter shape in world space.

    Rectangle: object space [-w/2, w/2] x [-h/2, h/2] at z = 0, normal +z;
    disk of radius R at z = 0, normal +z (an affine map scales the area by
    |ex x ey|); sphere of radius R under a uniform scale.
    """
    lin, offset = _linear_part(shape)
    if shape.type == "rectangle":
        w, h = shape.params["size"]
        ex, ey = lin @ [w / 2, 0, 0], lin @ [0, h / 2, 0]
        cross = np.cross(ex, ey)
        return EmitterGeometry(
            "rectangle",
            offset.copy(),
            cross / np.linalg.norm(cross),
            4.0 * float(np.linalg.norm(cross)),
        )
    if shape.type == "disk":
        r = shape.params["radius"]
        cross = np.cross(lin @ [r, 0, 0], lin @ [0, r, 0])
        return EmitterGeometry(
            "disk",
            offset.copy(),
            cross / np.linalg.norm(cross),
            math.pi * float(np.linalg.norm(cross)),
        )
    if shape.type == "sphere":
        scale = float(np.cbrt(abs(np.linalg.det(lin))))
        radius = shape.params["radius"] * scale
        centre = lin @ np.asarray(shape.params["center"], dtype=float) + offset
        return EmitterGeometry("sphere", centre, None, 4.0 * math.pi * radius**2, radius)
    if shape.type in TRIANGLE_EMITTERS:
        tri = triangles(shape)
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        areas = 0.5 * np.linalg.norm(cross, axis=1)
        total = float(areas.sum())
        if not total > 0.0:
            raise ValueError("a mesh area light needs triangles of non-zero area")
        centroid = (areas[:, None] * tri.mean(axis=1)).sum(axis=0) / total
        return EmitterGeometry(shape.type, centroid, None, total, None, _lobes(cross, areas))
    raise ValueError(f"an area light must be one of {EMITTER_SHAPES}, not {shape.type!r}")


def triangles(shape: Shape) -> np.ndarray:
    """World-space triangles (F, 3 vertices, 3) float64 of a mesh, cube or
    cylinder (its side as :data:`CYLINDER_FACETS` facets, wound outward)
    shape, counter-clockwise seen from the side they emit to (their normal)."""
    m = shape.to_world()
    if shape.type == "cylinder":
        p0 = np.asarray(shape.params["p0"], dtype=np.float64)
        p1 = np.asarray(shape.params["p1"], dtype=np.float64)
        axis = p1 - p0
        u = np.cross(
            axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 * np.linalg.norm(axis) else [0.0, 1.0, 0.0]
        )
        u /= np.linalg.norm(u)
        v = np.cross(axis / np.linalg.norm(axis), u)
        phi = np.linspace(0.0, 2 * math.pi, CYLINDER_FACETS, endpoint=False)
        ring = shape.params["radius"] * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v)
        positions = np.concatenate([p0 + ring, p1 + ring])
        k = np.arange(CYLINDER_FACETS)
        j = (k + 1) % CYLINDER_FACETS
        n = CYLINDER_FACETS  # counter-clockwise seen from outside: normals point outward
        faces = np.concatenate([np.stack([k, j, j + n], 1), np.stack([k, j + n, k + n], 1)])
        m = shape.to_world()
        world = positions @ m[:3, :3].T + m[:3, 3]
        tri = world[faces]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        outward = np.einsum(
            "ij,ij->i", cross, tri.mean(axis=1) - (m[:3, :3] @ (p0 + p1) / 2 + m[:3, 3])
        )
        return np.where((outward < 0)[:, None, None], tri[:, ::-1], tri)
    if shape.type == "cube":
        s = shape.params["size"] / 2.0
        corners = np.array([[x, y, z] for x in (-s, s) for y in (-s, s) for z in (-s, s)])
        quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
        faces = np.array(
            [(a, b, c) for q in quads for (a, b, c) in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))]
        )
        positions = corners
    elif "arrays" in shape.params:
        positions = np.asarray(shape.params["arrays"].positions, dtype=np.float64)
        faces = np.asarray(shape.params["arrays"].indices, dtype=np.int64)
    else:
        positions, faces = mesh_buffers(shape.params["file"])
    world = positions @ m[:3, :3].T + m[:3, 3]
    tri = world[faces]
    if np.linalg.det(m[:3, :3]) < 0:  # a mirroring transform flips the winding
        tri = tri[:, ::-1]
    return tri


def _lobes(cross: np.ndarray, areas: np.ndarray) -> tuple:
    """Group triangles by normal: ((n_g, A_g), ...), at most MAX_LOBES groups.
    Normals equal to 1e-6 are one group; beyond MAX_LOBES distinct normals the
    groups are the cells of an octahedral map of the sphere of directions
    (4 x 4 per face), n_g the normalised area-weighted sum of the group's
    normals and A_g its summed area (so that planar groups are exact)."""
    keep = areas > 0.0
    cross, areas = cross[keep], areas[keep]
    normals = cross / np.linalg.norm(cross, axis=1, keepdims=True)
    keys = np.round(normals * 1e6).astype(np.int64)
    _, group = np.unique(keys, axis=0, return_inverse=True)
    group = group.ravel()
    if group.max() + 1 > MAX_LOBES:
        octa = normals / np.abs(normals).sum(axis=1, keepdims=True)
        u = np.where(
            octa[:, 2] >= 0, octa[:, 0], (1 - np.abs(octa[:, 1])) * np.sign(octa[:, 0] + 1e-30)
        )
        v = np.where(
            octa[:, 2] >= 0, octa[:, 1], (1 - np.abs(octa[:, 0])) * np.sign(octa[:, 1] + 1e-30)
        )
        side = 4 if MAX_LOBES >= 32 else 2
        cell = np.clip(((u + 1) / 2 * side).astype(int), 0, side - 1) * side + np.clip(
            ((v + 1) / 2 * side).astype(int), 0, side - 1
        )
        group = cell * 2 + (octa[:, 2] >= 0)
        _, group = np.unique(group, return_inverse=True)
        group = group.ravel()
    out = []
    for g in range(group.max() + 1):
        sel = group == g
        summed = (normals[sel] * areas[sel, None]).sum(axis=0)
        norm = np.linalg.norm(summed)
        if norm > 0:
            out.append((summed / norm, float(areas[sel].sum())))
    return tuple(out)


def center_lobes(geo: EmitterGeometry) -> list:
    """``center``'s point lights of a triangle emitter: [(position (3,), unit
    normal (3,), area A_g)], one per lobe, each CENTER_OFFSET sqrt(A) in front
    of the centroid along its normal."""
    step = CENTER_OFFSET * math.sqrt(geo.area)
    return [(geo.centroid + n * step, n, a) for n, a in geo.lobes]


def _lattice(n: int) -> np.ndarray:
    """n points of a rank-1 (golden-ratio) lattice in [0, 1)^2, one per 1/n strip
    in u: stratified for any n, deterministic."""
    i = np.arange(n, dtype=np.float64)
    return np.stack([(i + 0.5) / n, np.mod(0.5 + i * _GOLDEN, 1.0)], axis=-1)


def stratified_points(shape: Shape, n: int):
    """N stratified points on an emitter, each standing for area A / N.

    Returns ``(positions (N, 3), normals (N, 3) unit outward, area_per_point)``.
    The maps from the unit square are area preserving (rectangle: affine;
    disk: Shirley-Chiu concentric; sphere: z = 1 - 2u, phi = 2 pi v), so equal
    weights are correct.
    """
    if n < 1:
        raise ValueError(f"samples:N needs N >= 1, got {n}")
    uv = _lattice(n)
    if shape.type in TRIANGLE_EMITTERS:
        return _triangle_points(shape, uv)
    geo = emitter_geometry(shape)
    lin, offset = _linear_part(shape)
    if geo.kind == "rectangle":
        w, h = shape.params["size"]
        local = np.stack([(uv[:, 0] - 0.5) * w, (uv[:, 1] - 0.5) * h, np.zeros(n)], axis=-1)
        pos = local @ lin.T + offset
        normals = np.repeat(geo.normal[None], n, axis=0)
    elif geo.kind == "disk":
        a, b = 2 * uv[:, 0] - 1, 2 * uv[:, 1] - 1
        use_a = np.abs(a) > np.abs(b)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(use_a, a, b)
            phi = np.where(use_a, (math.pi / 4) * (b / a), math.pi / 2 - (math.pi / 4) * (a / b))
        phi = np.nan_to_num(phi)
        rad = shape.params["radius"]
        local = np.stack([rad * r * np.cos(phi), rad * r * np.sin(phi), np.zeros(n)], axis=-1)
        pos = local @ lin.T + offset
        normals = np.repeat(geo.normal[None], n, axis=0)
    else:
        z = 1.0 - 2.0 * uv[:, 0]
        s = np.sqrt(np.maximum(0.0, 1.0 - z * z))
        phi = 2 * math.pi * uv[:, 1]
        normals = np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=-1)
        pos = geo.centroid + geo.radius * normals
    return pos, normals, geo.area / n


def _triangle_points(shape: Shape, uv: np.ndarray):
    """Stratified points over a triangle emitter: u picks the triangle in the
    area CDF and is rescaled within it, (u', v) maps to the triangle by the
    area-preserving b0 = 1 - sqrt(u'), b1 = v sqrt(u'); each point is nudged
    CENTER_OFFSET sqrt(A_i) along its triangle's normal."""
    tri = triangles(shape)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    areas = 0.5 * np.linalg.norm(cross, axis=1)
    cdf = np.cumsum(areas)
    total = cdf[-1]
    pick = np.minimum(np.searchsorted(cdf, uv[:, 0] * total, side="right"), len(areas) - 1)
    start = cdf[pick] - areas[pick]
    u = np.clip((uv[:, 0] * total - start) / np.maximum(areas[pick], 1e-300), 0.0, 1.0)
    su = np.sqrt(u)
    b0, b1 = 1.0 - su, uv[:, 1] * su
    t = tri[pick]
    normals = cross[pick] / np.maximum(np.linalg.norm(cross[pick], axis=1, keepdims=True), 1e-300)
    pos = (
        b0[:, None] * t[:, 0]
        + b1[:, None] * t[:, 1]
        + (1 - b0 - b1)[:, None] * t[:, 2]
        + normals * (CENTER_OFFSET * np.sqrt(areas[pick]))[:, None]
    )
    return pos, normals, total / len(uv)


#: The most points ``samples:N`` may put on one area light. The stratified
#: points' error in the direct light falls like 1/N for a smooth integrand, so
#: at this N it is far below any reference's noise; more only costs time
#: (each point is a shadow ray per camera sample).
MAX_STRATEGY_SAMPLES = 1 << 16


def parse_strategy(text: str):
    """``"center"`` -> ("center", 1); ``"samples:16"`` -> ("samples", 16).
    ``ValueError`` naming the accepted forms (1 <= N <= :data:`MAX_STRATEGY_SAMPLES`)."""
    if text == "center":
        return "center", 1
    if text.startswith("samples:"):
        try:
            n = int(text.split(":", 1)[1])
        except ValueError:
            n = 0
        if 1 <= n <= MAX_STRATEGY_SAMPLES:
            return "samples", n
    raise ValueError(
        f"area-light strategy must be 'center' or 'samples:N' with 1 <= N <= "
        f"{MAX_STRATEGY_SAMPLES}, got {text!r}"
    )
