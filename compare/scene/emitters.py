"""Area-light geometry and the two ways the Phong renderer turns an area light
into point lights (DESIGN.md, "Area light"):

- ``center``: one point light at the centroid with the cosine lobe
  I(w) = Le A max(0, ne.w) (rectangle, disk: one-sided), or the isotropic
  I = Le pi R^2 of a sphere;
- ``samples:N``: N stratified points over the emitter, each a lobe of
  Le (A / N) max(0, ne.w) with ne the emitter's normal at that point, which
  converges to the exact direct light as N grows.

All positions are world space; ``ne`` is the emitter's outward unit normal
(the side that emits). Arrays are numpy float64.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from compare.scene.model import Shape

__all__ = ["EmitterGeometry", "emitter_geometry", "stratified_points",
           "parse_strategy", "center_point", "MAX_STRATEGY_SAMPLES", "EMITTER_SHAPES", "CENTER_OFFSET"]

#: Shapes an area light may have.
EMITTER_SHAPES = ("rectangle", "disk", "sphere")

_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0

#: The ``center`` point light sits this fraction of sqrt(A) in front of a flat
#: emitter's centroid, so that rung R0's tiny proxy emitter there is not
#: coplanar with the black original (both renderers use this one point).
CENTER_OFFSET = 1e-4


@dataclass(frozen=True)
class EmitterGeometry:
    """``centroid`` (3,), ``normal`` (3,) unit (None for a sphere), ``area`` m^2,
    ``radius`` (sphere only), ``kind`` the shape type."""

    kind: str
    centroid: np.ndarray
    normal: np.ndarray | None
    area: float
    radius: float | None = None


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
        return EmitterGeometry("rectangle", offset.copy(), cross / np.linalg.norm(cross),
                               4.0 * float(np.linalg.norm(cross)))
    if shape.type == "disk":
        r = shape.params["radius"]
        cross = np.cross(lin @ [r, 0, 0], lin @ [0, r, 0])
        return EmitterGeometry("disk", offset.copy(), cross / np.linalg.norm(cross),
                               math.pi * float(np.linalg.norm(cross)))
    if shape.type == "sphere":
        scale = float(np.cbrt(abs(np.linalg.det(lin))))
        radius = shape.params["radius"] * scale
        centre = lin @ np.asarray(shape.params["center"], dtype=float) + offset
        return EmitterGeometry("sphere", centre, None, 4.0 * math.pi * radius ** 2, radius)
    raise ValueError(f"an area light must be one of {EMITTER_SHAPES}, not {shape.type!r}")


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
    geo = emitter_geometry(shape)
    uv = _lattice(n)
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
    raise ValueError(f"area-light strategy must be 'center' or 'samples:N' with 1 <= N <= "
                     f"{MAX_STRATEGY_SAMPLES}, got {text!r}")
